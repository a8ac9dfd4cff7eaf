"""``ronin benchmark``: every method on every sequence of named groups -> the paper's Table 2 layout
(ATE / RTE per method per group), Table 3 (body heading) where the ground truth has one, the
fraction-under-threshold figure, per-sequence plots, ``results.json``, ``table.md`` and one
self-contained ``report.html``.

One task = one (method, sequence): predicted and scored by ``ronin evaluate``'s own library path,
its row written to ``OUTDIR/runs/METHOD/SEQUENCE.json`` (and the aligned trajectories to ``.npz``)
as soon as it finishes, so ``--resume`` skips what is done and a failed sequence is a row with
its error, not the end of the run. Tasks run on ``ronin_cli.executors`` (serial, processes, Dask).
"""

from __future__ import annotations

import json
import os
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from ronin_cli.core.resample import interp_vectors
from ronin_cli.errors import RoninError
from ronin_cli.executors import SERIAL, Executor, run_all
from ronin_cli.predict import PredictConfig

# The paper's Table 2 columns, in its order; labels as printed.
PAPER_METHODS = ("ndi", "pdr", "ridi", "ionet", "resnet", "lstm", "tcn")
LABELS = {"ndi": "NDI", "pdr": "PDR", "ridi": "RIDI", "ionet": "IONet", "resnet": "RoNIN ResNet",
          "lstm": "RoNIN LSTM", "tcn": "RoNIN TCN"}
RESULT_FORMAT = 1


@dataclass(frozen=True)
class MethodSpec:
    """name: the column (``pdr``, ``resnet``, or any NAME of NAME=MODEL.onnx); config: how it predicts."""

    name: str
    config: PredictConfig

    @property
    def label(self) -> str:
        return LABELS.get(self.name, self.name)


def method_spec(text: str, orientation: str = "auto", heading_for_resnet: bool = True) -> MethodSpec:
    """``ndi`` / ``pdr`` / a shipped model (``ridi``, ``ionet``, ``resnet``, ``lstm``, ``tcn``) /
    ``NAME=path/to/model.onnx``. Each runs on one onnxruntime thread (tasks run side by side, and
    one thread keeps results identical across executors). The ResNet column also scores the
    shipped body-heading network where the ground truth has a heading (Table 3)."""
    from ronin_cli.shipped import resolve_model

    name, _, path = text.partition("=")
    name = name.strip()
    if not name:
        raise RoninError(f"--method {text!r}: expected NAME or NAME=MODEL.onnx")
    if name in ("ndi", "pdr") and not path:
        return MethodSpec(name, PredictConfig(method=name, orientation=orientation, heading="off"))
    model = resolve_model(path or name)
    if not os.path.exists(model):
        raise RoninError("model file not found", path=model)
    heading = "auto" if (name == "resnet" and heading_for_resnet) else "off"
    return MethodSpec(name, PredictConfig(method="model", model=model, orientation=orientation, threads=1,
                                          heading=heading))


def default_methods() -> list[str]:
    """The paper's seven where this install has them (a model not shipped is left out)."""
    from ronin_cli.shipped import shipped_model_path

    return [m for m in PAPER_METHODS if m in ("ndi", "pdr") or shipped_model_path(m)]


@dataclass(frozen=True)
class BenchTask:
    root: str
    sequence: str
    method: MethodSpec
    align: str
    out_dir: str
    sync_gt: bool = False

    @property
    def stem(self) -> str:
        return os.path.join(self.out_dir, "runs", self.method.name, self.sequence.replace(os.sep, "_"))


def run_task(task: BenchTask) -> dict:
    """Predict and score one sequence with one method; writes and returns its row (never raises
    for a bad sequence: the row then carries ``error``)."""
    from ronin_cli.evaluate import evaluate_log_path

    row: dict = {"format": RESULT_FORMAT, "sequence": task.sequence, "method": task.method.name,
                 "model_id": model_id(task.method)}
    try:
        result, traj = evaluate_log_path(os.path.join(task.root, task.sequence), task.method.config, task.align,
                                         sync_gt=task.sync_gt)
        row.update(result.row())
        row["method"] = task.method.name
        row["error"] = None
        scored: dict[str, np.ndarray] = {"time_s": result.time_s, "pred_xy_m": result.pred_xy_m,
                                         "gt_xy_m": result.gt_xy_m}
        if traj.sigma_xy_m is not None:   # the position sigmas (trajectory frame) and the turn the scoring gave it
            scored["sigma_xy_m"] = interp_vectors(result.time_s, traj.time_s, traj.sigma_xy_m)
            scored["rotation_deg"] = np.asarray(result.alignment.rotation_deg)
            if traj.corr_xy is not None:   # the ellipses' tilt
                scored["corr_xy"] = np.interp(result.time_s, traj.time_s, traj.corr_xy)
        arrays: dict[str, np.ndarray] | None = scored
    except RoninError as exc:
        row["error"] = str(exc)
        arrays = None
    except Exception as exc:  # noqa: BLE001 - one broken sequence must not end the benchmark
        row["error"] = f"unexpected {type(exc).__name__}: {str(exc).splitlines()[0][:160] if str(exc) else ''}"
        arrays = None
    os.makedirs(os.path.dirname(task.stem), exist_ok=True)
    if arrays is not None:
        tmp = task.stem + ".tmp.npz"
        np.savez(tmp, **arrays)  # type: ignore[arg-type]
        os.replace(tmp, task.stem + ".npz")
        _write_tum_pair(task, arrays)
    tmp = task.stem + ".json.tmp"
    with open(tmp, "w", encoding="utf-8") as handle:
        json.dump(row, handle, allow_nan=False, default=_jsonable)
    os.replace(tmp, task.stem + ".json")
    return row


def _write_tum_pair(task: BenchTask, arrays: dict[str, np.ndarray]) -> None:
    """The scored trajectory (aligned as scored) as ``<stem>.tum`` and the ground truth at the same
    times as ``runs/groundtruth/<sequence>.tum``, for ``evo_ape`` / ``evo_traj``."""
    from ronin_cli.io.writers import write_tum

    write_tum(task.stem + ".tum", arrays["time_s"], arrays["pred_xy_m"])
    truth = os.path.join(task.out_dir, "runs", "groundtruth", task.sequence.replace(os.sep, "_") + ".tum")
    os.makedirs(os.path.dirname(truth), exist_ok=True)
    write_tum(truth, arrays["time_s"], arrays["gt_xy_m"])


def _jsonable(value):
    if isinstance(value, (np.floating, np.integer)):
        return value.item()
    raise TypeError(f"not JSON: {type(value).__name__}")


def model_id(method: MethodSpec) -> str | None:
    """What identifies a method's model file (name, size, modification time), None for PDR / NDI."""
    path = method.config.model
    if not path:
        return None
    try:
        st = os.stat(path)
    except OSError:
        return None
    return f"{os.path.basename(path)}:{st.st_size}:{st.st_mtime_ns}"


def finished_row(task: BenchTask) -> dict | None:
    """The saved row of a task that finished (``--resume``), or None: a failed task is run again
    (its cause may have been fixed since)."""
    try:
        with open(task.stem + ".json", encoding="utf-8") as handle:
            row = json.load(handle)
    except (OSError, ValueError):
        return None
    if row.get("format") != RESULT_FORMAT or row.get("method") != task.method.name:
        return None
    if row.get("model_id") != model_id(task.method):   # the model file changed since: run again
        return None
    if row.get("error") is not None or not os.path.exists(task.stem + ".npz"):
        return None
    return row


@dataclass
class BenchmarkResult:
    groups: dict[str, list[str]]
    methods: list[str]
    rows: list[dict]
    protocol: dict
    skipped: int = 0                                     # rows taken from an earlier run (--resume)
    summary: dict = field(default_factory=dict)
    outage: list[dict] = field(default_factory=list)     # ronin_cli.outage's summary (--outage)

    def row(self, method: str, sequence: str) -> dict | None:
        for r in self.rows:
            if r["method"] == method and r["sequence"] == sequence:
                return r
        return None

    def failures(self) -> list[dict]:
        return [r for r in self.rows if r.get("error")]


def summarise(result: BenchmarkResult) -> dict:
    """Per group, per method: mean and median ATE / RTE over the sequences it scored, the median
    ratio of predicted to true path length, the count, the failures; and heading scores where
    there are any."""
    out: dict = {}
    for group, names in result.groups.items():
        out[group] = {}
        for method in result.methods:
            rows = [result.row(method, n) for n in names]
            ok = [r for r in rows if r is not None and not r.get("error")]
            entry: dict = {"n": len(ok), "of": len(names), "failed": [r["sequence"] for r in rows
                                                                       if r is not None and r.get("error")]}
            for key in ("ate_m", "rte_m"):
                values = [r[key] for r in ok]
                entry[f"{key}_mean"] = float(np.mean(values)) if values else None
                entry[f"{key}_median"] = float(np.median(values)) if values else None
            ratios = [r["length_ratio"] for r in ok if r.get("length_ratio") is not None]
            entry["length_ratio_median"] = float(np.median(ratios)) if ratios else None
            for key in ("heading_mse", "heading_mae_deg", "baseline_heading_mse", "baseline_heading_mae_deg"):
                values = [r[key] for r in ok if r.get(key) is not None]
                if values:
                    entry[f"{key}_mean"] = float(np.mean(values))
            out[group][method] = entry
    return out


def run_benchmark(root: str, groups: dict[str, list[str]], methods: list[MethodSpec], out_dir: str,
                  align: str = "first5m", executor: Executor = SERIAL, resume: bool = False,
                  sync_gt: bool = False, on_done: Callable[[dict], None] | None = None,
                  on_start: Callable[[int, int], None] | None = None,
                  outage_every_s: list[float] | None = None) -> BenchmarkResult:
    """Run every (method, sequence) task not already finished (with ``resume``), longest walks
    first (better packing on many workers), and write ``results.json``, ``table.md`` and
    ``report.html`` into ``out_dir``. With ``outage_every_s``, also the outage protocol
    (``ronin_cli.outage``: fixes from the ground truth every N seconds, fused) for every method but
    NDI on every sequence, into ``outage.json``, the table and the report."""
    if not groups:
        raise RoninError("no groups: give at least one --group NAME=LIST")
    os.makedirs(out_dir, exist_ok=True)
    sequences = list(dict.fromkeys(n for names in groups.values() for n in names))
    tasks = [BenchTask(root, s, m, align, out_dir, sync_gt) for m in methods for s in sequences]
    done: dict[int, dict] = {}
    if resume:
        for i, task in enumerate(tasks):
            row = finished_row(task)
            if row is not None:
                done[i] = row
    todo = [i for i in range(len(tasks)) if i not in done]
    todo.sort(key=lambda i: -_size(os.path.join(root, tasks[i].sequence)))
    if on_start is not None:
        on_start(len(todo), len(done))

    def finished(_k: int, row: dict) -> None:
        if on_done is not None:
            on_done(row)

    rows = run_all(run_task, [tasks[i] for i in todo], executor, finished)
    for i, row in zip(todo, rows):
        done[i] = row
    protocol = {
        "alignment": align,
        "alignment_text": ALIGN_TEXT.get(align, align),
        "orientation": methods[0].config.orientation if methods else "auto",
        "sync_gt": sync_gt,
        "metrics": "ATE: RMS of x and y position errors after alignment (m); RTE: the same over every "
                   "60 s window's displacement (m; scaled from the end point for shorter walks)",
        "executor": executor.describe(),
    }
    result = BenchmarkResult(groups=groups, methods=[m.name for m in methods],
                             rows=[done[i] for i in range(len(tasks))], protocol=protocol,
                             skipped=len(tasks) - len(todo))
    result.summary = summarise(result)
    if outage_every_s:
        from ronin_cli.outage import outage_rows, outage_summary

        rows = []
        for method in methods:
            if method.config.method == "ndi":
                continue
            for k, seq in enumerate(sequences):
                rows += outage_rows(os.path.join(root, seq), method.config, method.name, outage_every_s, seed=k)
        result.outage = outage_summary(rows)
        _atomic_text(os.path.join(out_dir, "outage.json"),
                     json.dumps({"rows": rows, "summary": result.outage}, indent=1, default=_jsonable))
    write_outputs(result, out_dir)
    return result


ALIGN_TEXT = {
    "first5m": "every method's trajectory is rotated and translated (no scale) onto the ground truth "
               "by a least-squares fit on its first >= 5 s and >= 5 m of walking (the paper aligns "
               "its baselines on the first 5 s; 5 m keeps the rotation from being fitted on noise)",
    "first5": "every method's trajectory is rotated and translated onto the ground truth by a fit on "
              "its first 5 s (the paper's protocol for its baselines)",
    "full": "every method's trajectory is rotated and translated by a fit on the whole walk (the TUM "
            "benchmark's ATE)",
    "none": "no rotation: each trajectory's start is moved onto the ground truth's",
}


def _size(path: str) -> int:
    if os.path.isfile(path):
        return os.path.getsize(path)
    total = 0
    for folder, _dirs, files in os.walk(path):
        total += sum(os.path.getsize(os.path.join(folder, f)) for f in files)
    return total


def _fmt(value: float | None) -> str:
    return "-" if value is None else f"{value:.2f}"


def table_markdown(result: BenchmarkResult) -> str:
    """Table 2 (and Table 3 where there are heading scores) as Markdown; best of each row in bold."""
    methods = result.methods
    head = "| group | metric | " + " | ".join(LABELS.get(m, m) for m in methods) + " |"
    lines = ["Table 2: position error (m), lower is better; best of each row in bold.", "",
             f"Alignment: {result.protocol['alignment_text']}.", "", head,
             "| --- | --- |" + " ---: |" * len(methods)]
    for group, names in result.groups.items():
        per = result.summary[group]
        for key, label in (("ate_m_mean", "ATE mean"), ("ate_m_median", "ATE median"),
                           ("rte_m_mean", "RTE mean"), ("rte_m_median", "RTE median"),
                           ("length_ratio_median", "path length ratio (median)")):
            values = [per[m].get(key) for m in methods]
            finite = [v for v in values if v is not None]
            if key == "length_ratio_median":   # best: nearest 1, predicted as long as the truth
                best = min(finite, key=lambda v: abs(v - 1.0)) if finite else None
            else:
                best = min(finite) if finite else None
            cells = []
            for m, v in zip(methods, values):
                text = _fmt(v)
                if per[m]["n"] < per[m]["of"] and v is not None:
                    text += f" ({per[m]['n']}/{per[m]['of']})"
                cells.append(f"**{text}**" if v is not None and v == best else text)
            lines.append(f"| {group} ({len(names)}) | {label} | " + " | ".join(cells) + " |")
    failures = result.failures()
    if failures:
        lines += ["", "Failed (not in the means; n/N marks a method that scored fewer sequences):", ""]
        lines += [f"- {r['method']} / {r['sequence']}: {r['error']}" for r in failures]
    if result.outage:
        from ronin_cli.outage import outage_markdown

        lines += ["", "Outages: fixes from the ground truth every N seconds (0.3 m of noise), fused (filter and "
                  "smoother), scored on every frame more than 1 s from a fix; RMS position error (m), mean over "
                  "the sequences.", "", outage_markdown(result.outage).rstrip()]
    heading = table3_rows(result)
    if heading:
        lines += ["", "Table 3: body heading against the ground truth's (mean over sequences): the body-heading "
                  "network, and the paper's baseline, the device heading aligned on the first 5 s.", "",
                  "| group | network | network MSE (sin, cos) | network MAE (deg) | device MSE | device MAE (deg) |",
                  "| --- | --- | ---: | ---: | ---: | ---: |"]
        for group, network, entry in heading:
            lines.append(f"| {group} | {network} | {_fmt4(entry['mse'])} | {_fmt(entry['mae'])} | "
                         f"{_fmt4(entry['baseline_mse'])} | {_fmt(entry['baseline_mae'])} |")
    return "\n".join(lines) + "\n"


def _fmt4(value: float | None) -> str:
    return "-" if value is None else f"{value:.4f}"


def table3_rows(result: BenchmarkResult) -> list[tuple[str, str, dict]]:
    """Per group with heading scores: (group, the network's column label or "-", {mse, mae,
    baseline_mse, baseline_mae}). The baseline is the device heading of the first method that has
    one (every method of a run uses the same orientation, so the same device heading)."""
    out = []
    for group, per in result.summary.items():
        network = next((m for m in result.methods if per[m].get("heading_mse_mean") is not None), None)
        base = next((m for m in result.methods if per[m].get("baseline_heading_mse_mean") is not None), None)
        if network is None and base is None:
            continue
        entry = {"mse": per[network]["heading_mse_mean"] if network else None,
                 "mae": per[network].get("heading_mae_deg_mean") if network else None,
                 "baseline_mse": per[base]["baseline_heading_mse_mean"] if base else None,
                 "baseline_mae": per[base].get("baseline_heading_mae_deg_mean") if base else None}
        out.append((group, f"body heading ({LABELS.get(network, network)} run)" if network else "-", entry))
    return out


def threshold_curves(result: BenchmarkResult, key: str, thresholds: np.ndarray) -> dict[str, np.ndarray]:
    """Per method: the fraction of all benchmarked sequences whose ``key`` (ate_m / rte_m) is under
    each threshold (a failed sequence counts as never under)."""
    sequences = list(dict.fromkeys(n for names in result.groups.values() for n in names))
    curves = {}
    for method in result.methods:
        values = []
        for s in sequences:
            r = result.row(method, s)
            values.append(np.inf if r is None or r.get("error") else r[key])
        v = np.asarray(values)
        curves[method] = (v[None, :] <= thresholds[:, None]).mean(axis=1)
    return curves


def write_outputs(result: BenchmarkResult, out_dir: str) -> None:
    """results.json, table.md, plots/*.svg and report.html (atomically each)."""
    from ronin_cli.html_report import write_report

    payload = {"format": RESULT_FORMAT, "protocol": result.protocol, "groups": result.groups,
               "methods": result.methods, "summary": result.summary,
               "rows": [{k: v for k, v in r.items() if k != "format"} for r in result.rows],
               "failed": [{"method": r["method"], "sequence": r["sequence"], "error": r["error"]}
                          for r in result.failures()]}
    _atomic_text(os.path.join(out_dir, "results.json"),
                 json.dumps(payload, indent=1, allow_nan=False, default=_jsonable))
    _atomic_text(os.path.join(out_dir, "table.md"), table_markdown(result))
    write_report(result, out_dir)


def _atomic_text(path: str, text: str) -> None:
    tmp = path + ".tmp"
    with open(tmp, "w", encoding="utf-8") as handle:
        handle.write(text)
    os.replace(tmp, path)


def parse_group(text: str, root: str) -> tuple[str, list[str]]:
    """``NAME=LIST``: LIST is a list file (one sequence per line) or comma-separated names."""
    from ronin_cli.io.sequence_list import read_list

    name, sep, spec = text.partition("=")
    if not sep or not name.strip() or not spec.strip():
        raise RoninError(f"--group {text!r}: expected NAME=LIST (a list file or comma-separated sequences)")
    if os.path.isfile(spec):
        names = read_list(spec)
    else:
        names = [s.strip() for s in spec.split(",") if s.strip()]
        missing = [s for s in names if not os.path.exists(os.path.join(root, s))]
        if missing and len(names) == 1:
            raise RoninError(f"--group {name}: {spec!r} is neither a list file nor a sequence in {root}")
    return name.strip(), names
