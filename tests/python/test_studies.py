"""Studies through the client: a 2x2 sweep of the (coarse) smoke case read back as a table
equal to the server's CSV, a sweep refused with the member and path named, the reproduction's
shape."""

from __future__ import annotations

import csv
import io
import math

import pytest
from conftest import RUN_TIMEOUT_S, coarse_smoke, smoke_case

from peridyn_client import ProblemError

E_VALUES = [200e6, 260e6]
SIGMA_VALUES = [4.5e6, 5.36e6]


@pytest.fixture(scope="module")
def sweep(alice):
    study = alice.sweep(
        coarse_smoke(),
        {"/material/E": E_VALUES, "/material/critical_stretch/sigma_max": SIGMA_VALUES},
    )
    return study.wait(progress=False, timeout=RUN_TIMEOUT_S)


def _same_cell(text: str, value) -> bool:
    """A CSV cell and the JSON table's value for it: numbers equal as doubles (null where the
    CSV has a value that is not finite), text equal as text."""
    try:
        number = float(text)
    except ValueError:
        return text == value
    if value is None:
        return not math.isfinite(number)
    return isinstance(value, (int, float)) and number == value


def test_sweep_members_are_the_cartesian_product(sweep):
    assert sweep.state == "succeeded", sweep.data
    members = sweep.members
    # The first axis varies slowest.
    assert [m.values for m in members] == [[e, s] for e in E_VALUES for s in SIGMA_VALUES]
    assert all(m.state == "succeeded" and m.job_id is not None for m in members)
    job = members[3].job()
    assert job.case()["material"]["E"] == E_VALUES[1]
    assert job.case()["material"]["critical_stretch"]["sigma_max"] == SIGMA_VALUES[1]


def test_sweep_table_equals_the_servers_csv(sweep):
    table = sweep.table("sweep", format="lists")
    rows = list(csv.reader(io.StringIO(sweep.table_csv("sweep"))))
    assert list(table.keys()) == rows[0]
    assert table.row_count == len(rows) - 1 == 4
    assert table.meta["pending"] == []
    for r, row in enumerate(rows[1:]):
        for name, text in zip(rows[0], row):
            assert _same_cell(text, table[name][r]), (r, name, text, table[name][r])
    assert table["/material/E"] == [e for e in E_VALUES for _ in SIGMA_VALUES]
    assert table.units["pull_max_force_N"] == "N"


def test_sweep_table_peaks_are_the_members_curves(sweep):
    """Each row's peak is the largest |force| on its member's curve (the table's cells carry
    10 significant digits)."""
    table = sweep.table("sweep", format="lists")
    for r, member in enumerate(sweep.members):
        curve = member.job().curve(format="lists")
        forces = [abs(f) for f in curve["pull_force_N"]]
        peak = max(forces)
        assert peak > 0
        assert table["pull_max_force_N"][r] == pytest.approx(peak, rel=1e-9)
        at = curve["pull_displacement_m"][forces.index(peak)]
        assert table["pull_displacement_at_max_m"][r] == pytest.approx(at, rel=1e-9)


def test_sweep_report_and_verdicts(sweep):
    report = sweep.report()
    assert report.startswith("# peridyn sweep of smoke") and "4 of 4 finished" in report
    assert sweep.verdicts() == []


def test_a_bad_sweep_names_the_member_and_path(alice):
    before = [s.id for s in alice.studies(owner="me")]
    with pytest.raises(ProblemError) as bad:
        alice.sweep(smoke_case(), {"/material/E": [227e6, -1.0]})
    assert bad.value.status == 422
    assert (1, "/material/E") in [(e.member, e.path) for e in bad.value.errors]
    assert all(e.member == 1 for e in bad.value.errors)  # member 0 is a valid case
    shown = str(bad.value).splitlines()[1]
    assert "/material/E" in shown and shown.count("member 1") == 1
    with pytest.raises(ProblemError) as missing:
        alice.sweep(smoke_case(), {"/material/no_such_field": [1.0]})
    assert missing.value.status == 422 and "/material/no_such_field" in missing.value.paths
    with pytest.raises(ValueError, match="JSON Pointer"):
        alice.sweep("smoke", {"material/E": [1.0]})
    assert [s.id for s in alice.studies(owner="me")] == before  # nothing was queued


def test_reproduce_has_its_tables_and_verdicts_before_anything_ran(alice):
    study = alice.reproduce(quick=True, variants=["literal"], only=["tear-x-dy0"])
    try:
        assert study.kind == "reproduce"
        assert study.members and all(m.key for m in study.members)
        assert any(m["variant"] == "literal" for m in study.members)
        assert "table1" in study.table_names
        verdicts = study.verdicts()
        assert verdicts and all("conclusion" in v and v["variants"] for v in verdicts)
        assert "pending" in study.report()
    finally:
        study.cancel()
    assert study.wait(progress=False, timeout=RUN_TIMEOUT_S).state == "cancelled"
