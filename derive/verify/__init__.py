"""The independent references the generated code is checked against: a plain numpy
CRBA/RNEA (numeric.py), Pinocchio built from the table (pinocchio_model.py), and the
comparison that `eomgen check` prints (check.py). Used by checks and tests only."""
