"""What the MPI tests read from a run's folder, and how they compare two runs' columns."""
import csv
import os


def read_curve(d):
    """curve.csv: its header and the rows as floats."""
    with open(os.path.join(d, "curve.csv")) as f:
        rows = list(csv.reader(f))
    return rows[0], [[float(x) for x in r] for r in rows[1:]]


def read_particles(d):
    """particles.csv: the rows as floats (header dropped)."""
    with open(os.path.join(d, "particles.csv")) as f:
        rows = list(csv.reader(f))
    return [[float(x) for x in r] for r in rows[1:]]


def rel_columns(a, b, cols, nrows):
    """The largest |a - b| over the first nrows rows of each column, relative to that column's largest |a|."""
    worst = 0.0
    for c in cols:
        scale = max(abs(r[c]) for r in a[:nrows]) if nrows else 0
        if scale == 0:
            continue
        for ra, rb in zip(a[:nrows], b[:nrows]):
            worst = max(worst, abs(ra[c] - rb[c]) / scale)
    return worst
