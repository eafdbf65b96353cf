"""The independent references the generated code is checked against: a plain numpy
CRBA/RNEA (numeric.py), Pinocchio built from the table (pinocchio_model.py), and the
comparison that `eomgen check` prints (check.py). Used by checks (the CLI's and the
report's check table) and tests only, never to compute what the other stages return."""
