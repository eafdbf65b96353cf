"""eomgen: symbolic equations of motion of robot manipulators, emitted as fast, verified
numpy, C, JAX and CasADi code.

The names a user needs:
  load_robot(source, *, tip=None, base=None, lock=None) -> Robot
                     a DH table (.toml/.json), a URDF (.urdf) or a zoo robot by name
  robot_from_dict(data, **fields) -> Robot     the same table as a dict or keywords
  robot_from_toolbox(dhrobot) -> Robot         a Robotics Toolbox for Python DHRobot
  Robot, Link                                  the immutable robot description
  derive_model(robot, method="newton-euler", *, symbolic_inertia=False, regressor=False,
               derivatives=False) -> Model     every symbolic term: model.M, model.tau, ...
  generate(robot, outdir="generated", *, model=None, backend="all", force=False)
                     writes outdir/<name>/ (numpy and C; JAX and CasADi when named)
  load(folder, backend="auto") -> module       a generated folder's functions
  compile_model(model, backend="auto") -> module   generate into a temporary folder and load
  identify(...), Identification, read_samples  identification from logged samples
  TableError, TableWarning, OutputError, BuildError, SamplesError   the errors

The stages live in the subpackages eomgen.derive (robot inputs to symbolic terms) and
eomgen.codegen (the code generator, which knows nothing of robots).
"""

from .derive.version import __version__
from .derive.errors import TableError, TableWarning
from .derive.tables.robot import Link, Robot, robot_from_dict, zoo_names
from .derive.tables.load import load_robot
from .derive.tables.toolbox import robot_from_toolbox
from .derive.tables.samples import SamplesError, read_samples
from .derive.model import Model, derive_model
from .derive.export import compile_model, generate
from .derive.identify import Identification, identify    # Dask on use
from .codegen.build import BuildError
from .codegen.load import load
from .codegen.write import OutputError

__all__ = ["__version__", "TableError", "TableWarning", "Link", "Robot", "load_robot",
           "robot_from_dict", "robot_from_toolbox", "zoo_names", "read_samples",
           "SamplesError", "Model", "derive_model", "generate", "compile_model",
           "Identification", "identify", "load", "BuildError", "OutputError"]
