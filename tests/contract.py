"""The run summary contract (docs/summary_json.md): the keys every run summary must have (shared by the tests).

Read from the registry (tsto_mdo/registry.py): the entries marked ``contract``; the C of
docs/summary_json.md, which tests/test_docs.py checks against them.
"""
from tsto_mdo import registry

CONTRACT_2 = registry.contract()
VEHICLE_CONTRACT = registry.contract("vehicle")  # what `tsto vehicle` writes


def _object(prefix: str) -> list[str]:
    """The contract keys of one summary object (e.g. ``first_stage.delta_v_m_s``)."""
    return [q.key[len(prefix) + 1:] for q in registry.SUMMARY if q.contract and q.key.startswith(prefix + ".")]


DV_FIRST = _object("first_stage.delta_v_m_s")
DV_UPPER = _object("upper_stage.delta_v_m_s")
ORBIT = _object("upper_stage.orbit")
