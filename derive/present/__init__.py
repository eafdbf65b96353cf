"""What a person reads: the lecture's steps and readable terms (steps.py) and the
self-contained HTML report (report.py)."""
