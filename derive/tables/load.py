"""One dispatch from a source (a zoo name, a table file, a URDF file) to its reader.

The readers (robot.py's tables, urdf.py, toolbox.py) know the Robot type; only this
module knows the readers, so the imports point one way.
"""

from __future__ import annotations

from pathlib import Path

from ..errors import TableError
from .robot import Robot, parse_table, read_table_file, zoo_names, zoo_path
from .urdf import load_urdf


def load_robot(source: str | Path, *, tip: str | None = None, base: str | None = None,
               lock: dict[str, float] | None = None) -> Robot:
    """Read and validate a robot: a table file (.toml or .json), a URDF file (.urdf) or a
    zoo robot by name.

    For a URDF, the chain runs from link `base` (default: the root) to link `tip`
    (default: the one leaf, when the tree has one), and `lock` = {joint: value} fixes joints
    off or on that chain (value in rad or m; joints off the chain default to 0), as the
    CLI's --base, --tip and --lock; see eomgen.derive.tables.urdf. A table takes none of
    the three (TableError if given).

    A bare zoo name (`"puma560"`, a str without a folder or suffix) always means the zoo
    robot, whatever the working folder holds; write `./puma560` for a local file of that
    name. A file must be a regular file (a symlink to one is fine) of bounded size. Raises
    TableError with a one-line message naming the file, the link and the field.
    """
    path = Path(source)
    is_urdf = path.suffix.lower() == ".urdf"
    if not is_urdf:
        given = [k for k, v in (("tip", tip), ("base", base), ("lock", lock)) if v]
        if given:
            raise TableError(f"{', '.join(given)}: for a URDF only (a table is one chain "
                             "already)", file=str(source))
    if isinstance(source, str) and source in zoo_names():
        return parse_table(zoo_path(source).read_bytes(), f"{source}.toml", suffix=".toml",
                           display=source, bundled=True)
    if is_urdf:
        return load_urdf(path, base=base, tip=tip, lock=lock)
    raw = read_table_file(path, str(source))
    return parse_table(raw, path.name, suffix=path.suffix.lower(), display=str(source))
