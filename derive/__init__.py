"""eomgen's derivations: robot descriptions to symbolic equations of motion with SymPy.

The few names a user needs:
  load_robot(source) -> Robot      a DH table file (.toml/.json) or a zoo robot by name
  Robot, Link                      the immutable robot description (derive.tables.robot)
  derive_model(robot, method="newton-euler", *, symbolic_inertia=False, regressor=False)
                     -> Model      every symbolic quantity: model.M, model.tau, ...
  TableError                       the one-line error of a bad table
The pipeline's stages are its subpackages: tables, core, dynamics, then model, and after
it export (the bridge to codegen), verify, analysis, present and the cli.
"""

__version__ = "0.1.0"

from .errors import TableError  # noqa: E402
from .model import Model, derive_model  # noqa: E402
from .tables.robot import Link, Robot, load_robot, zoo_names  # noqa: E402

__all__ = ["TableError", "Link", "Robot", "Model", "load_robot", "derive_model", "zoo_names",
           "__version__"]
