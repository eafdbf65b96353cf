"""How a robot comes in: the DH table's schema and validation (robot.py), the safe
expression grammar of its values (expr.py) and the bundled zoo (robots/*.toml)."""
