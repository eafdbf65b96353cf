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
  TableError, TableWarning, ReplacedWarning, OutputError, BuildError, SamplesError
                     the errors and warnings

The stages live in the subpackages eomgen.derive (robot inputs to symbolic terms) and
eomgen.codegen (the code generator, which knows nothing of robots).
"""

from pathlib import Path as _Path

# Run from a source tree (this folder beside derive/ and codegen/, as in the repository,
# with the tree on sys.path and eomgen not installed, or installed elsewhere): the
# subpackages are the sibling folders. An installed eomgen holds them inside itself.
if not (_Path(__file__).parent / "derive").is_dir() and \
        (_Path(__file__).parent.parent / "derive" / "version.py").is_file():
    __path__.append(str(_Path(__file__).parent.parent))

from .derive.version import __version__  # noqa: E402
from .derive.errors import ReplacedWarning, TableError, TableWarning  # noqa: E402
from .derive.tables.robot import Link, Robot, robot_from_dict, zoo_names  # noqa: E402
from .derive.tables.load import load_robot  # noqa: E402
from .derive.tables.toolbox import robot_from_toolbox  # noqa: E402
from .derive.tables.samples import SamplesError, read_samples  # noqa: E402
from .derive.model import Model, derive_model  # noqa: E402
from .derive.export import compile_model, generate  # noqa: E402
from .derive.identify import Identification, identify  # noqa: E402  # Dask on use
from .codegen.build import BuildError  # noqa: E402
from .codegen.load import load  # noqa: E402
from .codegen.write import OutputError  # noqa: E402

__all__ = ["__version__", "TableError", "TableWarning", "ReplacedWarning", "Link", "Robot", "load_robot",
           "robot_from_dict", "robot_from_toolbox", "zoo_names", "read_samples",
           "SamplesError", "Model", "derive_model", "generate", "compile_model",
           "Identification", "identify", "load", "BuildError", "OutputError"]
