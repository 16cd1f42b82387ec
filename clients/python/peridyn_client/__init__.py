"""peridyn_client: submit, follow and analyse peridynd jobs and studies from Python.

    from peridyn_client import Client
    client = Client("http://127.0.0.1:8080", token)   # or $PERIDYN_URL, $PERIDYN_TOKEN
    job = client.submit("smoke").wait()
    curve = job.curve()                               # a DataFrame when pandas is installed

The package needs only the standard library; it returns NumPy arrays and pandas DataFrames
when those are installed. See docs/python.md in the peridyn repository.
"""

from . import cases
from .client import Client, Job, Member, Study
from .columns import Columns, unit_of
from .errors import (
    FieldError,
    JobDeleted,
    PeridynError,
    ProblemError,
    ServerUnavailable,
    WaitTimeout,
)
from .snapshot import Snapshot

__version__ = "0.1.0"

__all__ = [
    "Client",
    "Columns",
    "FieldError",
    "Job",
    "JobDeleted",
    "Member",
    "PeridynError",
    "ProblemError",
    "ServerUnavailable",
    "Snapshot",
    "Study",
    "WaitTimeout",
    "cases",
    "unit_of",
]
