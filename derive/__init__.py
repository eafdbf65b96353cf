"""eomgen's derivations: robot descriptions to symbolic equations of motion with SymPy.

The few names a user needs:
  load_robot(source) -> Robot      a DH table file (.toml/.json) or a zoo robot by name
  robot_from_dict(data, **fields) -> Robot   the same table as a dict or keywords
  robot_from_toolbox(dhrobot) -> Robot       a Robotics Toolbox for Python DHRobot
  Robot, Link                      the immutable robot description (derive.tables.robot)
  derive_model(robot, method="newton-euler", *, symbolic_inertia=False, regressor=False)
                     -> Model      every symbolic quantity: model.M, model.tau, ...
  compile_model(model, backend="auto") -> module   the generated functions, loaded
  TableError                       the one-line error of a bad table
The pipeline's stages are its subpackages: tables, core, dynamics, then model, and after
it export (the bridge to codegen), verify, analysis, present and the cli.
"""

__version__ = "0.1.0"

from .errors import TableError  # noqa: E402
from .export import compile_model  # noqa: E402
from .model import Model, derive_model  # noqa: E402
from .tables.robot import Link, Robot, load_robot, robot_from_dict, zoo_names  # noqa: E402
from .tables.toolbox import robot_from_toolbox  # noqa: E402
from .identify import Identification, identify  # noqa: E402  (Dask on use)
from .tables.samples import read_samples  # noqa: E402

__all__ = ["TableError", "Link", "Robot", "Model", "load_robot", "robot_from_dict",
           "robot_from_toolbox", "identify", "Identification", "read_samples",
           "derive_model", "compile_model", "zoo_names", "__version__"]
