"""The client: :class:`Client` talks to one peridynd as one user; :class:`Job` and
:class:`Study` are what it submits."""

from __future__ import annotations

import csv
import io
import json
import os
from pathlib import Path
from typing import (
    Any,
    Callable,
    Dict,
    Iterator,
    List,
    Mapping,
    Optional,
    Sequence,
    TypeVar,
    Union,
)

from . import cases as case_files
from . import columns as tables
from ._follow import Deadline, follow
from ._http import Transport
from ._progress import ProgressBar, eta_text
from ._sse import Event, StreamState
from .errors import JobDeleted, PeridynError, ProblemError, WaitTimeout
from .snapshot import Snapshot, make_snapshot, vtu_points

# A job's and a study's final states alike.
JOB_FINAL_STATES = ("succeeded", "failed", "cancelled")

EventCallback = Callable[[str, Any], None]
"""Called with each event's type and its parsed data while a run is followed."""

_CURVE_PAGE = 10_000  # the server's own page size for a JSON curve
_LIST_PAGE = 200  # the largest list page the server gives


class Client:
    """A connection to one peridynd, as the user the token belongs to.

    Args:
        url: the server, e.g. ``http://127.0.0.1:8080``; default ``$PERIDYN_URL``.
        token: a bearer token (``peridynd token add NAME`` prints one); default
            ``$PERIDYN_TOKEN``.
        timeout_s: seconds to wait for any one ordinary request.
        stream_idle_timeout_s: seconds an event stream may stay silent before it is taken for
            dead and opened again (the server sends a heartbeat every 15 s by default).
    """

    def __init__(
        self,
        url: Optional[str] = None,
        token: Optional[str] = None,
        *,
        timeout_s: float = 30.0,
        stream_idle_timeout_s: float = 45.0,
    ) -> None:
        url = url or os.environ.get("PERIDYN_URL")
        if not url:
            raise ValueError("no server: pass url= or set PERIDYN_URL (e.g. http://127.0.0.1:8080)")
        token = token if token is not None else os.environ.get("PERIDYN_TOKEN")
        if not token:
            raise ValueError(
                "no token: pass token= or set PERIDYN_TOKEN (peridynd token add NAME prints one)"
            )
        self.transport = Transport(url, token.strip(), timeout_s)
        self.stream_idle_timeout_s = stream_idle_timeout_s

    @property
    def url(self) -> str:
        return self.transport.url

    def __repr__(self) -> str:
        return f"Client({self.url!r})"

    # --- plumbing shared by Job and Study -------------------------------------------------

    def _get(self, path: str, **query: Any) -> Any:
        return self.transport.request("GET", path, query=query).json()

    def _pages(self, path: str, query: Mapping[str, Any]) -> Iterator[Dict[str, Any]]:
        """Every item of a cursor-paged list (``items`` and ``next_cursor``)."""
        cursor: Optional[str] = None
        while True:
            page = self._get(path, **query, cursor=cursor)
            yield from page["items"]
            cursor = page.get("next_cursor")
            if not cursor:
                return

    # --- the server and the caller ---------------------------------------------------------

    def health(self) -> Dict[str, Any]:
        """The server's status, version, queue size and executor (needs no token)."""
        return self._get("/api/v1/health")

    def me(self) -> Dict[str, Any]:
        """Who the token belongs to and what they store: ``{"name", "admin", "storage"}``
        (``storage``: bytes by kind, ``total_bytes``, ``quota_bytes``, ``over_quota``)."""
        return self._get("/api/v1/me")

    # --- jobs --------------------------------------------------------------------------------

    def submit(self, case: case_files.CaseLike, *, idempotency_key: Optional[str] = None) -> "Job":
        """Queue a job.

        Args:
            case: a case document (dict), the path of a case file, or the name of one of the
                repository's cases (``"smoke"``; :func:`peridyn_client.cases.names`).
            idempotency_key: a retry with the same key and case answers the job created first.

        Raises:
            ProblemError: the server refused the case; ``status`` is 422 for an invalid case and
                ``errors`` carry the JSON Pointer ``path`` and ``message`` of each fault.
        """
        document = case_files.resolve(case)
        headers = {"Idempotency-Key": idempotency_key} if idempotency_key else None
        record = self.transport.request(
            "POST", "/api/v1/jobs", body={"case": document}, headers=headers, ok=(202,)
        ).json()
        return Job(self, record)

    def job(self, job_id: int) -> "Job":
        """A job by id (any user's: reads are open to every user; changes are not)."""
        return Job(self, self._get(f"/api/v1/jobs/{int(job_id)}"))

    def jobs(
        self, *, state: Optional[str] = None, owner: Optional[str] = None, page_size: int = 50
    ) -> Iterator["Job"]:
        """Every job, newest first, fetched page by page as the iteration goes.

        Args:
            state: only jobs in this state (queued, running, succeeded, failed, cancelled).
            owner: only this user's jobs (``"me"``: the caller's).
            page_size: jobs per request (1 to 200).
        """
        _check_page_size(page_size, _LIST_PAGE)
        query = {"state": state, "owner": owner, "limit": page_size}
        for record in self._pages("/api/v1/jobs", query):
            yield Job(self, record)

    # --- studies -----------------------------------------------------------------------------

    def sweep(
        self,
        base_case: Union[case_files.CaseLike, int],
        axes: Mapping[str, Sequence[Any]],
    ) -> "Study":
        """Run a case once for every combination of the axes' values (the first axis varying
        slowest), as a study.

        Args:
            base_case: a case (dict, file path or name, as for :meth:`submit`) or the id of a
                stored case.
            axes: JSON Pointer into the case -> its values, e.g.
                ``{"/material/E": [2e8, 3e8], "/material/critical_stretch/sigma_max": [...]}``.
                Each path must exist in the base case.

        Raises:
            ProblemError: a member's case is invalid; each error names the ``member`` (its
                index) and the ``path`` into its case. Nothing is queued then.
        """
        if not isinstance(axes, Mapping) or not axes:
            raise ValueError("a sweep needs at least one axis: {json_pointer: [values...]}")
        sweep = []
        for path, values in axes.items():
            if not isinstance(path, str) or not path.startswith("/"):
                raise ValueError(
                    f"a sweep axis is a JSON Pointer such as /material/E, got {path!r}"
                )
            if isinstance(values, (str, bytes)) or not isinstance(values, Sequence) or not values:
                raise ValueError(
                    f"sweep axis {path}: values must be a non-empty list, got {values!r}"
                )
            sweep.append({"path": path, "values": list(values)})
        body: Dict[str, Any] = {"study": "sweep", "sweep": sweep}
        if isinstance(base_case, int) and not isinstance(base_case, bool):
            body["case_id"] = base_case
        else:
            body["base_case"] = case_files.resolve(base_case)
        return self._submit_study(body)

    def reproduce(
        self,
        quick: bool = True,
        variants: Optional[Sequence[str]] = None,
        *,
        only: Optional[Sequence[str]] = None,
        rate_scale: Optional[float] = None,
        auto_dt: Optional[bool] = None,
        rate_study: Optional[Sequence[float]] = None,
        thickness_study: Optional[bool] = None,
        variant_only: Optional[Sequence[str]] = None,
    ) -> "Study":
        """Run the reproduction of the PVC-foam SCB study (the options of ``peridyn
        reproduce``) as a study.

        Args:
            quick: twice the study's particle spacing (an eighth of the particles).
            variants: further variants to run beside the main one (``["literal"]``).
            only: only these study cases (``scb-mode1``, ``tear-x-dy0``, ...).
            rate_scale: every case's loading-rate scale (> 0); None: the cases' own.
            auto_dt, rate_study, thickness_study, variant_only: as ``peridyn reproduce``.
        """
        options: Dict[str, Any] = {
            "quick": quick,
            "variants": list(variants) if variants is not None else None,
            "only": list(only) if only is not None else None,
            "rate_scale": rate_scale,
            "auto_dt": auto_dt,
            "rate_study": list(rate_study) if rate_study is not None else None,
            "thickness_study": thickness_study,
            "variant_only": list(variant_only) if variant_only is not None else None,
        }
        body = {
            "study": "reproduce",
            "options": {k: v for k, v in options.items() if v is not None},
        }
        return self._submit_study(body)

    def _submit_study(self, body: Dict[str, Any]) -> "Study":
        answer = self.transport.request("POST", "/api/v1/studies", body=body, ok=(202,)).json()
        return self.study(answer["id"])

    def study(self, study_id: int) -> "Study":
        """A study by id, with its members."""
        return Study(self, self._get(f"/api/v1/studies/{int(study_id)}"))

    def studies(self, *, owner: Optional[str] = None, page_size: int = 50) -> Iterator["Study"]:
        """Every study, newest first (each fetched whole, with its members, when reached)."""
        _check_page_size(page_size, _LIST_PAGE)
        for item in self._pages("/api/v1/studies", {"owner": owner, "limit": page_size}):
            yield self.study(item["id"])


def _check_page_size(page_size: int, most: int) -> None:
    if not isinstance(page_size, int) or not 1 <= page_size <= most:
        raise ValueError(f"page_size must be an integer from 1 to {most}, got {page_size!r}")


class _Run:
    """What a job and a study share: the record as last read (``data``; its fields are also
    items, ``job["attempt"]``), re-reading it, and following its events to the end."""

    _collection = ""  # the API's collection: jobs or studies

    def __init__(self, client: Client, record: Mapping[str, Any]) -> None:
        self.client = client
        self.data: Dict[str, Any] = dict(record)

    @property
    def id(self) -> int:
        return int(self.data["id"])

    @property
    def state(self) -> str:
        return str(self.data["state"])

    @property
    def finished(self) -> bool:
        """Succeeded, failed or cancelled."""
        return self.state in JOB_FINAL_STATES

    def __getitem__(self, key: str) -> Any:
        return self.data[key]

    @property
    def _path(self) -> str:
        return f"/api/v1/{self._collection}/{self.id}"

    def refresh(self: _RunT) -> _RunT:
        """Read the record again."""
        self.data = self.client._get(self._path)
        return self

    # Each kind says how it is named, how far along it is and what its events change.
    def _label(self) -> str:
        raise NotImplementedError

    def _fraction(self) -> Optional[float]:
        raise NotImplementedError

    def _status_text(self) -> str:
        raise NotImplementedError

    def _apply(self, kind: str, data: Any) -> bool:
        """Take in one event; True once it says the run has finished."""
        raise NotImplementedError

    def _follow(
        self: _RunT,
        progress: bool,
        timeout: Optional[float],
        on_event: Optional[EventCallback],
        stream: Optional[StreamState] = None,
    ) -> _RunT:
        deadline = Deadline(timeout)
        bar = ProgressBar(self._label(), progress)

        def draw() -> None:
            bar.update(self._fraction(), self._status_text(), force=self.finished)

        def refresh() -> bool:
            self.refresh()
            if stream is not None and stream.last_event_id is None:
                stream.last_event_id = str(self.data.get("last_event_id", 0))
            draw()
            return self.finished

        def handle(event: Event) -> bool:
            data = event.json()
            if on_event is not None:
                on_event(event.event, data)
            done = self._apply(event.event, data)
            draw()
            return done

        def timed_out() -> WaitTimeout:
            return WaitTimeout(
                f"{self._label()} is still {self.state} ({self._fraction() or 0.0:.0%} done) "
                f"after {timeout} s",
                self,
            )

        try:
            follow(
                self.client.transport,
                f"{self._path}/events",
                refresh=refresh,
                on_event=handle,
                headers=lambda s: {"Last-Event-ID": s.last_event_id} if s.last_event_id else {},
                deadline=deadline,
                idle_timeout_s=self.client.stream_idle_timeout_s,
                timed_out=timed_out,
                stream_state=stream,
            )
        finally:
            bar.close()
        return self


_RunT = TypeVar("_RunT", bound=_Run)


class Job(_Run):
    """A job on the server: its record as last read (``data``) and what can be done with it.

    The record's fields are attributes (``job.state``, ``job.progress``) and items
    (``job["attempt"]``); :meth:`refresh` reads it again.
    """

    _collection = "jobs"

    def __init__(self, client: Client, record: Mapping[str, Any]) -> None:
        super().__init__(client, record)
        self._positions: Optional[bytes] = None  # reference positions, fetched once

    @property
    def case_name(self) -> str:
        return str(self.data.get("case_name", ""))

    @property
    def owner(self) -> str:
        return str(self.data.get("owner", ""))

    @property
    def progress(self) -> Optional[Dict[str, Any]]:
        return self.data.get("progress")

    @property
    def error(self) -> Optional[str]:
        return self.data.get("error")

    def __repr__(self) -> str:
        return f"<Job {self.id} {self.case_name} {self.state}>"

    # --- following it ---------------------------------------------------------------------

    def wait(
        self,
        progress: bool = True,
        timeout: Optional[float] = None,
        *,
        on_event: Optional[EventCallback] = None,
    ) -> "Job":
        """Follow the job's event stream until it has finished; return the job as it ended.

        The stream resumes after the last event seen (``Last-Event-ID``) when the connection
        drops or the server restarts (its jobs go back to the queue and run again); while the
        server is away the client retries with backoff.

        Args:
            progress: show a progress bar on stderr when stderr is a terminal.
            timeout: seconds to wait at most; None: until it finishes.
            on_event: called with each event's type (``state``, ``progress``, ``curve``,
                ``snapshot``, ``message``, ``end``, ...) and parsed data.

        Raises:
            WaitTimeout: (a ``TimeoutError``) the job had not finished in ``timeout`` seconds;
                ``.last`` is the job as last seen.
            JobDeleted: the job was deleted while followed.
        """
        return self._follow(progress, timeout, on_event, StreamState())

    def _label(self) -> str:
        return f"job {self.id} {self.case_name}"

    def _fraction(self) -> Optional[float]:
        return 1.0 if self.state == "succeeded" else (self.progress or {}).get("fraction")

    def _status_text(self) -> str:
        p = self.progress or {}
        if not p or self.finished:
            return self.state
        eta = eta_text(p.get("eta_s"))
        step, broken = p.get("step", 0), p.get("broken_bonds", 0)
        return f"{self.state} step {step} broken {broken} {eta}".rstrip()

    def _apply(self, kind: str, data: Any) -> bool:
        if kind == "state" and isinstance(data, dict):
            self.data.update({k: v for k, v in data.items() if k in self.data and k != "id"})
            return self.finished
        if kind == "progress" and isinstance(data, dict):
            self.data["progress"] = data
        elif kind == "deleted":
            raise JobDeleted(f"job {self.id} was deleted while it was being followed")
        elif kind == "end" and isinstance(data, dict):
            return data.get("reason") in ("job finished", "job deleted")
        return False

    # --- results --------------------------------------------------------------------------

    def curve(self, format: str = "auto", *, page_size: int = _CURVE_PAGE) -> Any:
        """The force-displacement series of every observable, so far or final.

        Columns, named like the server's CSV header and carrying their units: ``step``,
        ``time_s``, ``stage`` (the stage's index), ``broken_bonds``, then for each observable
        ``<name>_displacement_m`` and ``<name>_force_N``. Long curves are read page by page.

        Args:
            format: ``auto`` (a pandas DataFrame when pandas is installed, else
                :class:`~peridyn_client.columns.Columns` of NumPy arrays when NumPy is, else of
                lists), or ``pandas``, ``numpy``, ``lists``.
            page_size: points per request (1 to 100,000).
        """
        _check_page_size(page_size, 100_000)
        points: List[Dict[str, Any]] = []
        observables: List[str] = []
        after = -1
        while True:
            page = self.client._get(f"{self._path}/curve", after=after, limit=page_size)
            observables = page["observables"]
            points += page["points"]
            if page.get("next_after") is None:
                break
            after = page["next_after"]
        names = ["step", "time_s", "stage", "broken_bonds"]
        for o in observables:
            names += [f"{o}_displacement_m", f"{o}_force_N"]
        cols: Dict[str, List[Any]] = {n: [] for n in names}
        for p in points:
            cols["step"].append(p["step"])
            cols["time_s"].append(p["time_s"])
            cols["stage"].append(p["stage_index"])
            cols["broken_bonds"].append(p["broken_bonds"])
            for k, o in enumerate(observables):
                cols[f"{o}_displacement_m"].append(p["displacement_m"][k])
                cols[f"{o}_force_N"].append(p["force_N"][k])
        return tables.build(names, cols, format, {"job_id": self.id, "observables": observables})

    def curve_csv(self) -> str:
        """The whole curve as the server's CSV text."""
        return self.client.transport.request(
            "GET", f"{self._path}/curve", query={"format": "csv"}, accept="text/csv"
        ).text()

    def summary(self) -> Dict[str, Any]:
        """The core's run summary of a finished job (max force, displacement at max, steps,
        broken bonds, timings). Raises :class:`ProblemError` (409) before it has finished."""
        return self.client._get(f"{self._path}/summary")

    def case(self) -> Dict[str, Any]:
        """The case document the job runs."""
        return self.client._get(f"{self._path}/case")

    def snapshots(self) -> List[Dict[str, Any]]:
        """The job's snapshots so far: index, step, time_s, stage_index, particles (the last is
        the final state of a finished job)."""
        return list(self.client._get(f"{self._path}/snapshots")["items"])

    def snapshot(self, index: Union[int, str] = "latest", format: str = "auto") -> Snapshot:
        """One snapshot: positions, displacement and damage of every particle.

        Args:
            index: the snapshot's index (0, 1, ...; negative counts from the end) or
                ``"latest"``.
            format: ``auto`` (NumPy arrays when NumPy is installed, else lists), ``numpy`` or
                ``lists``.
        """
        fmt = tables.resolve_format(format)
        fmt = "numpy" if fmt == "pandas" else fmt
        if index == "latest" or (isinstance(index, int) and index < 0):
            listed = self.snapshots()
            position = -1 if index == "latest" else int(index)
            if not listed or -position > len(listed):
                raise IndexError(f"job {self.id} has {len(listed)} snapshot(s), no index {index}")
            index = int(listed[position]["index"])
        if not isinstance(index, int) or isinstance(index, bool):
            raise TypeError(f"a snapshot index is an integer or 'latest', got {index!r}")
        path = f"{self._path}/snapshots/{index}"
        response = self.client.transport.request("GET", path, accept="application/octet-stream")
        if self._positions is None:
            vtu = self.client.transport.request("GET", f"{path}/vtu", accept="application/xml")
            self._positions = vtu_points(vtu.body, f"{path}/vtu")
        return make_snapshot(self.id, index, response.body, self._positions, fmt, path)

    def final_state(self, format: str = "auto") -> Snapshot:
        """The last snapshot of a finished job (see :meth:`snapshot`)."""
        if not self.finished:
            self.refresh()
        if not self.finished:
            raise PeridynError(
                f"job {self.id} is {self.state}; its final state exists once it has finished "
                "(job.wait() first)"
            )
        return self.snapshot("latest", format)

    def download(self, folder: Union[str, "os.PathLike[str]"]) -> List[Path]:
        """Write the job's results into ``folder`` (created if need be) and return the files:
        ``job-<id>-curve.csv`` (the curve), ``job-<id>-<index>.vtu`` for every snapshot and
        ``job-<id>.pvd`` (the series, for ParaView: File > Open the .pvd), ``job-<id>-final.csv``
        (each particle's position, displacement and damage in the last snapshot),
        ``job-<id>-case.json`` and, once finished, ``job-<id>-summary.json``."""
        out = Path(folder)
        out.mkdir(parents=True, exist_ok=True)
        written: List[Path] = []

        def write(name: str, data: Union[str, bytes]) -> None:
            path = out / name
            path.write_bytes(data.encode("utf-8") if isinstance(data, str) else data)
            written.append(path)

        stem = f"job-{self.id}"
        write(f"{stem}-case.json", json.dumps(self.case(), indent=2) + "\n")
        write(f"{stem}-curve.csv", self.curve_csv())
        listed = self.snapshots()
        series = []
        for info in listed:
            name = f"{stem}-{info['index']}.vtu"
            vtu = self.client.transport.request(
                "GET", f"{self._path}/snapshots/{info['index']}/vtu", accept="application/xml"
            )
            write(name, vtu.body)
            series.append((float(info["time_s"]), name))
        if series:
            write(f"{stem}.pvd", pvd_text(series))
            final = self.snapshot(int(listed[-1]["index"]), "lists")
            write(f"{stem}-final.csv", particles_csv(final))
        self.refresh()
        if self.data.get("summary") is not None:
            write(f"{stem}-summary.json", json.dumps(self.data["summary"], indent=2) + "\n")
        return written

    # --- changing it ------------------------------------------------------------------------

    def cancel(self) -> "Job":
        """Ask the server to cancel the job (its owner or an admin may): a queued job is
        cancelled at once, a running one stops at the solver's next poll (``wait()`` for it).
        Raises :class:`ProblemError` (403) for another user's job, (409) for a finished one."""
        self.data = self.client.transport.request(
            "POST", f"{self._path}/cancel", ok=(200, 202)
        ).json()
        return self

    def rerun(self) -> "Job":
        """Queue a new job with the same case, owned by the caller."""
        record = self.client.transport.request("POST", f"{self._path}/rerun", ok=(202,)).json()
        return Job(self.client, record)

    def delete(self) -> None:
        """Delete the job and its results (not while it runs; its owner or an admin)."""
        self.client.transport.request("DELETE", self._path, ok=(204,))


def pvd_text(series: Sequence[tuple]) -> str:
    """A ParaView collection of (time_s, file) pairs, as the core's write_pvd writes it."""
    lines = ['<?xml version="1.0"?>', '<VTKFile type="Collection" version="1.0">', " <Collection>"]
    for time_s, name in series:
        lines.append(f'  <DataSet timestep="{time_s!r}" part="0" file="{name}"/>')
    lines += [" </Collection>", "</VTKFile>", ""]
    return "\n".join(lines)


def particles_csv(s: Snapshot) -> str:
    """One row per particle, the columns of the CLI's particle CSV."""
    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow(["id", "x_m", "y_m", "z_m", "ux_m", "uy_m", "uz_m", "damage"])
    for i, (x, u, d) in enumerate(zip(s.positions, s.displacement, s.damage)):
        writer.writerow([i, *(repr(float(v)) for v in (*x, *u, d))])
    return out.getvalue()


class Member:
    """One member of a study: a run of one case (``job_id`` is None while it waits for another
    member's result)."""

    def __init__(self, study: "Study", record: Mapping[str, Any]) -> None:
        self.study = study
        self.data: Dict[str, Any] = dict(record)

    @property
    def index(self) -> int:
        return int(self.data["index"])

    @property
    def key(self) -> str:
        return str(self.data["key"])

    @property
    def state(self) -> str:
        return str(self.data["state"])

    @property
    def job_id(self) -> Optional[int]:
        return self.data.get("job_id")

    @property
    def values(self) -> Optional[List[Any]]:
        """A sweep member's value of each axis."""
        return self.data.get("values")

    def job(self) -> Optional[Job]:
        """The member's job, read from the server (None while it has none)."""
        return None if self.job_id is None else self.study.client.job(self.job_id)

    def __getitem__(self, key: str) -> Any:
        return self.data[key]

    def __repr__(self) -> str:
        return f"<Member {self.index} {self.key} {self.state} job {self.job_id}>"


class Study(_Run):
    """A study on the server (the reproduction or a sweep): its record as last read (``data``),
    its members and its tables."""

    _collection = "studies"

    @property
    def kind(self) -> str:
        return str(self.data.get("kind", ""))

    @property
    def members(self) -> List[Member]:
        """The members as last read (:meth:`refresh` reads them again)."""
        return [Member(self, m) for m in self.data.get("members", [])]

    @property
    def table_names(self) -> List[str]:
        return list(self.data.get("tables", []))

    def __repr__(self) -> str:
        members = len(self.data.get("members", []))
        return f"<Study {self.id} {self.kind} {self.state} {members} members>"

    def wait(
        self,
        progress: bool = True,
        timeout: Optional[float] = None,
        *,
        on_event: Optional[EventCallback] = None,
    ) -> "Study":
        """Follow the study's events until every member has finished; return the study.

        A study's events carry no ids: after a dropped connection or a server restart the
        client connects again and the server sends the whole study first. Arguments and errors
        as :meth:`Job.wait`.
        """
        return self._follow(progress, timeout, on_event)

    def _label(self) -> str:
        return f"study {self.id} {self.kind}"

    def _fraction(self) -> Optional[float]:
        # The study's own progress changes when a member ends; its members' progress events
        # move the bar in between.
        members = self.data.get("members") or []
        if not members:
            return self.data.get("progress")
        done = [
            1.0 if m.get("state") == "succeeded" else float(m.get("fraction") or 0.0)
            for m in members
        ]
        return sum(done) / len(done)

    def _status_text(self) -> str:
        counts = self.data.get("counts") or {}
        return (self.state + " " + " ".join(f"{n} {s}" for s, n in sorted(counts.items()))).rstrip()

    def _apply(self, kind: str, data: Any) -> bool:
        if kind == "study" and isinstance(data, dict):
            self.data.update(data)
            return self.finished
        if kind == "member" and isinstance(data, dict) and "member" in data:
            for m in self.data.get("members", []):
                if m.get("index") == data["member"]:
                    fields = ("state", "fraction", "analysed", "job_id")
                    m.update({k: data[k] for k in fields if k in data})
        elif kind == "end" and isinstance(data, dict):
            return data.get("reason") == "study finished"
        return False

    def table(self, name: Optional[str] = None, format: str = "auto") -> Any:
        """One of the study's tables, from the members finished so far (a sweep's one table is
        ``sweep``; the study lists its own in ``table_names``). Numbers are numbers, text is
        text, and a value that is not finite is NaN (None in lists); ``pending`` (in
        ``.attrs`` or ``.meta``) lists the member keys of the rows still to come.

        Args:
            name: the table; default the study's first.
            format: as :meth:`Job.curve`.
        """
        name = name or (self.table_names[0] if self.table_names else "sweep")
        t = self.client._get(f"{self._path}/tables/{name}")
        names = list(t["columns"])
        return tables.build(
            names,
            tables.from_rows(names, t["rows"]),
            format,
            {
                "name": t["name"],
                "pending": list(t.get("pending", [])),
                "markdown": t.get("markdown", ""),
            },
        )

    def table_csv(self, name: Optional[str] = None) -> str:
        """One table as the server's CSV (the bytes ``peridyn reproduce`` writes)."""
        name = name or (self.table_names[0] if self.table_names else "sweep")
        return self.client.transport.request(
            "GET", f"{self._path}/tables/{name}", query={"format": "csv"}, accept="text/csv"
        ).text()

    def verdicts(self) -> List[Dict[str, Any]]:
        """The study's conclusions checked against each variant's numbers: items of
        ``{"conclusion", "variants": [{"variant", "shown", "holds", "note"}]}`` (``holds`` is
        None while what a conclusion needs has not run; empty for a sweep)."""
        return list(self.client._get(f"{self._path}/verdicts")["items"])

    def report(self) -> str:
        """The study's report (markdown) from the members finished so far."""
        return self.client.transport.request(
            "GET", f"{self._path}/report", accept="text/markdown"
        ).text()

    def cancel(self) -> "Study":
        """Cancel the members not yet finished (the study's owner or an admin)."""
        self.data = self.client.transport.request(
            "POST", f"{self._path}/cancel", ok=(200, 202)
        ).json()
        return self


__all__ = ["Client", "Job", "Study", "Member", "ProblemError"]
