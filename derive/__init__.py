"""eomgen's derivations: DH tables to symbolic equations of motion with SymPy."""

__version__ = "0.1.0"

from .errors import TableError  # noqa: E402
from .robot import Link, Robot, load_robot, zoo_names  # noqa: E402

__all__ = ["TableError", "Link", "Robot", "load_robot", "zoo_names", "__version__"]
