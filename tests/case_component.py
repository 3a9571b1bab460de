"""One component alone in a problem, its case inputs' defaults set from a case as the
vehicle and mission groups set them (tsto_mdo.components.case_io.set_case_input_defaults):
the components take no case config, so a test that runs one on its own builds it here."""
from __future__ import annotations

import openmdao.api as om

from tsto_mdo.components.case_io import set_case_input_defaults


class CaseModel(om.Group):
    """``component`` promoted as ``name`` under a group that sets its case inputs from ``config``."""

    def initialize(self):
        self.options.declare("config", desc="tsto_mdo.case.CaseConfig of the inputs' defaults")
        self.options.declare("component", types=om.ExplicitComponent)
        self.options.declare("name", types=str, default="c")

    def setup(self):
        self.add_subsystem(self.options["name"], self.options["component"], promotes=["*"])

    def configure(self):
        set_case_input_defaults(self, self.options["config"])


def case_problem(config, component, name: str = "c", **problem_kwargs) -> om.Problem:
    """An (unset-up) problem of ``component`` with its case inputs' defaults from ``config``."""
    return om.Problem(model=CaseModel(config=config, component=component, name=name), reports=False,
                      **problem_kwargs)
