"""The folder of a Monte Carlo run: ``run.json``, the stored parts, their manifests, resume.

A run directory holds ``run.json`` (the spec, the hash of the preset's values and the code
version: :func:`run_manifest`), the flights in parts and, at the end, the table of all flights
(:mod:`mfi.experiments.montecarlo_output`).  Each chunk is flown in contiguous parts (the layout,
``layout[c]`` the flights of each part of chunk ``c``, is fixed by the spec:
:func:`mfi.experiments.montecarlo.part_layout`); each part is
``chunks/chunk-CCCCC-part-PPPPP.csv``, written atomically when its flights finish, and then its
entry (its flights, row count and SHA-256) is written, atomically, into its chunk's manifest
``chunks/chunk-CCCCC.json`` (:func:`store_part`).  On resume and again before the table is
written every part is checked against its entry (:func:`verify`: the checksum, exactly its
flights): a damaged, missing or edited part gets one ``mfi: warning:`` line and is flown again,
never used.  A run that fails before its first part is stored removes what it wrote
(:func:`remove_run`).
"""

from __future__ import annotations

import csv
import hashlib
import io
import json
import sys
from dataclasses import asdict
from pathlib import Path

from mfi.cache import code_version
from mfi.errors import MfiInputError
from mfi.experiments.montecarlo_spec import MonteCarloSpec
from mfi.io import (
    ensure_dir,
    folder_owner,
    release_claim,
    write_csv_atomic,
    write_json_atomic,
)
from mfi.model import default_model
from mfi.schema import MC_FLIGHT, MONTECARLO_COLUMNS
from mfi.sensing.suites import get_suite

__all__ = ["Layout", "all_parts", "part_name", "manifest_path", "load_manifests", "verify",
           "store_part", "run_manifest", "differences", "prepare", "check_resumable", "remove_run",
           "remove_empty", "flights_kept", "warn"]

#: ``layout[c][p]``: the flights of part ``p`` of chunk ``c``, contiguous and in order.
Layout = list[list[range]]


def all_parts(layout: Layout) -> list[tuple[int, int]]:
    """Every ``(chunk, part)`` of the run, in the order of its flights."""
    return [(c, p) for c, parts in enumerate(layout) for p in range(len(parts))]


def part_name(c: int, p: int) -> str:
    """File name of part ``p`` of chunk ``c`` (in ``chunks/``)."""
    return f"chunk-{c:05d}-part-{p:05d}.csv"


def manifest_path(out: Path, c: int) -> Path:
    """The manifest of chunk ``c``: its stored parts."""
    return out / "chunks" / f"chunk-{c:05d}.json"


def _sha256(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def warn(msg: str) -> None:
    """One ``mfi: warning:`` line on stderr."""
    sys.stderr.write(f"mfi: warning: {msg}\n")


def load_manifests(out: Path, n_chunks: int, warn) -> dict[int, dict]:
    """The parts each chunk's manifest lists (an unreadable manifest lists none, with a
    warning: its parts are flown again)."""
    got = {}
    for c in range(n_chunks):
        path = manifest_path(out, c)
        got[c] = {}
        if not path.is_file():
            continue
        try:
            parts = json.loads(path.read_text(encoding="utf-8"))["parts"]
            if not isinstance(parts, dict):
                raise TypeError
            got[c] = parts
        except (OSError, ValueError, KeyError, TypeError):
            warn(f"{path} is unreadable; flying the flights of chunk {c} again")
    return got


def flights_kept(out: Path, n_chunks: int) -> int:
    """Flights the manifests of ``out`` list as stored (0 where they cannot be read)."""
    listed = load_manifests(out, n_chunks, lambda msg: None)
    return sum(e.get("rows", 0) for m in listed.values() for e in m.values()
               if isinstance(e, dict))


def _check_part(out: Path, idx: range, name: str, entry: dict | None
                ) -> tuple[list[dict] | None, str | None]:
    """The rows of a stored part (flights ``idx``) if it is intact, else ``(None, why)``
    (``why`` None: simply not stored yet, nothing to warn about)."""
    if entry is None:
        return None, None  # not stored (a file without an entry: cut off before its entry)
    try:
        data = (out / "chunks" / name).read_bytes()
    except FileNotFoundError:
        return None, "is missing"
    except OSError as e:
        return None, f"cannot be read ({e.strerror})"
    if entry.get("sha256") != _sha256(data):
        return None, "does not match its checksum in the manifest (cut short or edited)"
    try:
        rows = list(csv.DictReader(io.StringIO(data.decode("utf-8"))))
    except (UnicodeDecodeError, csv.Error):
        return None, "is not a CSV table"
    flights = [r.get(MC_FLIGHT.name) for r in rows]
    if (entry.get("rows") != len(idx) or entry.get("flights") != [idx.start, idx.stop]
            or flights != [str(i) for i in idx]
            or any(None in r or None in r.values() for r in rows)
            or (rows and list(rows[0]) != list(MONTECARLO_COLUMNS))):
        return None, f"does not hold exactly the flights {idx.start}-{idx.stop - 1}"
    return rows, None


def verify(out: Path, layout: Layout, warn) -> tuple[dict, list[tuple[int, int]], dict]:
    """Check every stored part against its manifest entry (file there, checksum, the flights
    it must hold); returns the rows of the intact ones by ``(chunk, part)``, the parts still
    to fly (in order) and the manifests.  A damaged part gets one warning and is flown again,
    never used."""
    manifests = load_manifests(out, len(layout), warn)
    good, todo = {}, []
    for c, p in all_parts(layout):
        name, idx = part_name(c, p), layout[c][p]
        rows, why = _check_part(out, idx, name, manifests[c].get(name))
        if rows is None:
            if why is not None:
                warn(f"{out / 'chunks' / name} {why}; flying its flights {idx.start}-"
                     f"{idx.stop - 1} again")
                del manifests[c][name]
            todo.append((c, p))
        else:
            good[c, p] = rows
    return good, todo, manifests


def store_part(out: Path, manifests: dict, c: int, p: int, idx: range, rows: list[list]) -> None:
    """Store part ``p`` of chunk ``c`` (the flights ``idx``): its CSV file (atomically), then
    its entry (flights, rows, SHA-256 of the file) in its chunk's manifest (atomically)."""
    name = part_name(c, p)
    data = write_csv_atomic(out / "chunks" / name, MONTECARLO_COLUMNS, rows).read_bytes()
    manifests[c][name] = {"flights": [idx.start, idx.stop], "rows": len(rows),
                          "sha256": _sha256(data)}
    write_json_atomic(manifest_path(out, c), {"chunk": c, "parts": manifests[c]})


def run_manifest(spec: MonteCarloSpec) -> dict:
    """What ``run.json`` holds: the spec, the preset's values and the code version."""
    model = default_model(spec.preset)
    own = asdict(spec)
    if own["disturbance"] is None:  # as in runs from before disturbances existed
        del own["disturbance"]
    if not spec.sensed:  # as in runs from before sensing existed
        del own["sensors"], own["estimator"]
    else:  # the suite's values, so that an edited suite file is not resumed
        own["sensor_values"] = [repr(s) for s in get_suite(spec.sensors).sensors]
    return own | {"model_key": model.key(), "preset_parameters": model.preset.summary(),
                  "code": code_version()}


def differences(theirs: dict, mine: dict) -> str:
    """The changed entries of two manifests, in words."""
    out = []
    for k in [*mine, *(k for k in theirs if k not in mine)]:
        if k == "preset_parameters" or theirs.get(k) == mine.get(k):
            continue
        if k == "model_key":
            a, b = theirs.get("preset_parameters", {}), mine["preset_parameters"]
            changed = [f"{p} {a.get(p)} -> {b[p]}" for p in b if a.get(p) != b[p]]
            out.append("preset values " + (", ".join(changed) if changed else "(not shown)"))
        elif k == "code":
            out.append(f"code version {theirs.get(k)} -> {mine[k]}")
        else:
            out.append(f"--{k.replace('_', '-')} {theirs.get(k)} -> {mine.get(k)}")
    return "; ".join(out)


def prepare(spec: MonteCarloSpec, out: Path, resume: bool, layout: Layout
            ) -> tuple[list[tuple[int, int]], bool, dict]:
    """Write or check ``run.json``; return the parts still to fly, whether the run is new and
    the chunks' manifests."""
    mine = run_manifest(spec)
    manifest = out / "run.json"
    if manifest.is_file():
        if not resume:
            raise MfiInputError(f"{out} already holds a Monte Carlo run; pass --resume to "
                                "continue it or choose another --out")
        try:
            theirs = json.loads(manifest.read_text(encoding="utf-8"))
        except (OSError, ValueError) as e:
            raise MfiInputError(f"cannot resume {out}: its run.json is unreadable ({e}); "
                                "choose another --out") from None
        if theirs != mine:
            raise MfiInputError(f"cannot resume {out}: the run there differs in "
                                f"{differences(theirs, mine)}; use the same options or "
                                "another --out")
        _, todo, manifests = verify(out, layout, warn)
        return todo, False, manifests
    ensure_dir(out / "chunks")
    write_json_atomic(manifest, mine)
    return all_parts(layout), True, {c: {} for c in range(len(layout))}


def check_resumable(out: Path) -> None:
    """A one-line error if ``out`` holds no Monte Carlo run to resume."""
    if (out / "run.json").is_file():
        return
    owner = folder_owner(out) if out.is_dir() else None
    what = ("does not exist" if not out.exists() else
            f"holds the output of mfi {owner}, not a Monte Carlo run"
            if owner not in (None, "montecarlo") else "holds no Monte Carlo run (no run.json)")
    raise MfiInputError(f"nothing to resume: {out} {what}; drop --resume to start a run "
                        "there, or pass the --out of the run to continue")


def remove_empty(out: Path) -> None:
    """Remove the directory ``out`` if it is empty."""
    try:
        out.rmdir()
    except OSError:
        pass


def remove_run(out: Path, existed: bool, marked: bool) -> None:
    """Undo a fresh run that stored no part: its manifest, the part files cut off before their
    entry, the chunk folder, the folder's mark and the directory."""
    (out / "run.json").unlink(missing_ok=True)
    for f in (out / "chunks").glob("chunk-*-part-*.csv"):
        f.unlink(missing_ok=True)
    remove_empty(out / "chunks")
    if marked:
        release_claim(out)
    if not existed:
        remove_empty(out)
