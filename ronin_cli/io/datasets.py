"""Preparing public datasets for evaluation and training: ``ronin prepare``.

The Indoor Location Competition 2.0 sample data (``github:location-competition/indoor-location-
competition-20``, MIT licence) comes as a repository: ``data/<site>/<floor>/path_data_files/<id>.txt``
traces, each floor's ``geojson_map.json`` plan beside them. ``prepare_indoor_location`` reads a
copy of it (a bare git directory, a clone, or an unpacked download) and writes, under the output
folder (never committed: it is data):

- ``<site>_<floor>_<id>.txt``: every trace, as read by ``read_log`` (its waypoints the ground truth)
- ``all.txt`` and ``floors/<site>_<floor>.txt``: sequence lists (one trace name per line)
- ``maps/<site>_<floor>.json``: the floor plans
- ``folds/fold_<k>.txt``: ``k`` = 0..K-1, whole floors per fold (a floor is never in two folds),
  for cross-validation; ``train.txt`` / ``val.txt`` hold fold 0 out.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
from collections.abc import Callable
from dataclasses import dataclass

from ronin_cli.errors import DataError

TRACE = re.compile(r"^data/(site[^/]+)/([^/]+)/path_data_files/([^/]+)\.txt$")
MAP = re.compile(r"^data/(site[^/]+)/([^/]+)/geojson_map\.json$")


@dataclass(frozen=True)
class Prepared:
    out_dir: str
    traces: int
    floors: dict[str, int]          # floor -> traces written
    missing: int                    # traces the copy does not hold (e.g. large files left out of it)
    folds: list[list[str]]          # floors per fold


def _git_dir(src: str) -> str | None:
    if os.path.isfile(os.path.join(src, "HEAD")) and os.path.isdir(os.path.join(src, "objects")):
        return src
    if os.path.isdir(os.path.join(src, ".git")):
        return os.path.join(src, ".git")
    return None


def _listing(src: str) -> tuple[list[tuple[str, str]], str | None]:
    """(path inside the dataset, git object id or file path) of every trace and map, and the git
    directory when ``src`` is one."""
    git = _git_dir(src)
    entries: list[tuple[str, str]] = []
    if git is not None and not os.path.isdir(os.path.join(src, "data")):
        done = subprocess.run(["git", "--git-dir", git, "ls-tree", "-r", "HEAD"], capture_output=True, text=True)
        if done.returncode != 0:
            raise DataError(f"git cannot list it ({done.stderr.strip()[:120]})", path=src)
        for line in done.stdout.splitlines():
            meta, _, name = line.partition("\t")
            if TRACE.match(name) or MAP.match(name):
                entries.append((name, meta.split()[2]))
        return entries, git
    root = os.path.join(src, "data") if os.path.isdir(os.path.join(src, "data")) else src
    for folder, _dirs, files in os.walk(root):
        for name in files:
            full = os.path.join(folder, name)
            rel = "data/" + os.path.relpath(full, root).replace(os.sep, "/")
            if TRACE.match(rel) or MAP.match(rel):
                entries.append((rel, full))
    return entries, None


def _present(git: str, ids: list[str]) -> set[str]:
    """The object ids the git directory holds (a partial copy may lack the large ones)."""
    env = dict(os.environ, GIT_NO_LAZY_FETCH="1")
    done = subprocess.run(["git", "--git-dir", git, "cat-file", "--batch-check"], input="\n".join(ids) + "\n",
                          capture_output=True, text=True, env=env)
    return {ln.split()[0] for ln in done.stdout.splitlines() if ln and not ln.endswith(" missing")}


def _copy_objects(git: str, pairs: list[tuple[str, str]]) -> None:
    """Write each (object id, target path) of the git directory with one ``cat-file --batch``."""
    env = dict(os.environ, GIT_NO_LAZY_FETCH="1")
    proc = subprocess.Popen(["git", "--git-dir", git, "cat-file", "--batch"], stdin=subprocess.PIPE,
                            stdout=subprocess.PIPE, env=env)
    assert proc.stdin is not None and proc.stdout is not None
    proc.stdin.write(("\n".join(sha for sha, _ in pairs) + "\n").encode())
    proc.stdin.close()
    for _sha, target in pairs:
        header = proc.stdout.readline().split()
        if len(header) < 3:
            raise DataError("git stopped reading objects", path=git)
        size = int(header[2])
        data = proc.stdout.read(size)
        proc.stdout.read(1)   # the newline after each object
        with open(target, "wb") as handle:
            handle.write(data)
    proc.wait()


def assign_folds(groups: dict[str, int], k: int) -> list[list[str]]:
    """``groups`` (name -> size) dealt into ``k`` folds of similar total size, largest first, each
    group whole; ties go to the fold with fewer groups, then the lower index (deterministic)."""
    if k < 2:
        raise DataError(f"cross-validation needs at least 2 folds, got {k}")
    if len(groups) < k:
        raise DataError(f"{len(groups)} groups cannot fill {k} folds")
    folds: list[list[str]] = [[] for _ in range(k)]
    sizes = [0] * k
    for name, size in sorted(groups.items(), key=lambda kv: (-kv[1], kv[0])):
        target = min(range(k), key=lambda i: (sizes[i], len(folds[i]), i))
        folds[target].append(name)
        sizes[target] += size
    return folds


def prepare_indoor_location(src: str, out_dir: str, folds: int = 5,
                            on_progress: Callable[[int, int], None] | None = None) -> Prepared:
    """Copy the Indoor Location Competition traces of ``src`` into ``out_dir`` with sequence
    lists, floor plans and floor-wise folds (see the module docstring)."""
    if not os.path.isdir(src):
        raise DataError("not a folder", path=src, hint="Pass the dataset's repository (a clone or its git directory)")
    entries, git = _listing(src)
    traces = [(name, ref) for name, ref in entries if TRACE.match(name)]
    if not traces:
        raise DataError("holds no data/<site>/<floor>/path_data_files/*.txt traces", path=src,
                        hint="Pass the root of the indoor-location-competition-20 repository")
    os.makedirs(os.path.join(out_dir, "floors"), exist_ok=True)
    os.makedirs(os.path.join(out_dir, "maps"), exist_ok=True)
    os.makedirs(os.path.join(out_dir, "folds"), exist_ok=True)
    present = _present(git, [ref for _, ref in entries]) if git else None
    by_floor: dict[str, list[str]] = {}
    copies: list[tuple[str, str]] = []
    missing = 0
    for name, ref in entries:
        match = TRACE.match(name) or MAP.match(name)
        assert match is not None
        floor = f"{match.group(1)}_{match.group(2)}"
        if present is not None and ref not in present:
            missing += TRACE.match(name) is not None
            continue
        if TRACE.match(name):
            seq = f"{floor}_{match.group(3)}"
            target = os.path.join(out_dir, seq + ".txt")
            by_floor.setdefault(floor, []).append(seq + ".txt")
        else:
            target = os.path.join(out_dir, "maps", floor + ".json")
        copies.append((ref, target))
    step = 200
    for i in range(0, len(copies), step):
        chunk = copies[i:i + step]
        if git:
            _copy_objects(git, chunk)
        else:
            for ref, target in chunk:
                shutil.copyfile(ref, target)
        if on_progress:
            on_progress(min(i + step, len(copies)), len(copies))
    names = sorted(n for seqs in by_floor.values() for n in seqs)
    _write_list(os.path.join(out_dir, "all.txt"), names)
    for floor, seqs in by_floor.items():
        _write_list(os.path.join(out_dir, "floors", floor + ".txt"), sorted(seqs))
    dealt = assign_folds({f: len(s) for f, s in by_floor.items()}, folds)
    for k, floors in enumerate(dealt):
        _write_list(os.path.join(out_dir, "folds", f"fold_{k}.txt"), sorted(n for f in floors for n in by_floor[f]))
    _write_list(os.path.join(out_dir, "val.txt"), sorted(n for f in dealt[0] for n in by_floor[f]))
    _write_list(os.path.join(out_dir, "train.txt"), sorted(n for fs in dealt[1:] for f in fs for n in by_floor[f]))
    return Prepared(out_dir, len(names), {f: len(s) for f, s in sorted(by_floor.items())}, missing, dealt)


def _write_list(path: str, names: list[str]) -> None:
    with open(path, "w", encoding="utf-8") as handle:
        handle.write("\n".join(names) + ("\n" if names else ""))
