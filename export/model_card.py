"""Write a model card (markdown) for a shipped model from what the run and the evaluation wrote.

    python -m ronin_export.model_card --run runs/resnet_oxiod --onnx models/ronin_resnet.onnx \
        --eval val_resnet.json --baselines val_baselines.json --export-log export.txt \
        --command "ronin train ..." --out models/ronin_resnet.md

Every number in the card comes from those files: the run's config.toml and log.csv, the
`ronin evaluate --json` outputs (the ONNX model through the runtime, and PDR/NDI), the export's
parity line.
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import platform
import re


def _rows(path: str) -> list[dict]:
    with open(path, encoding="utf-8") as handle:
        return list(csv.DictReader(handle))


def _export_summary(lines: list[str]) -> list[str]:
    """The export log's result lines (the check against the reference, the recorded direction span)."""
    picked = [line.strip() for line in lines
              if "max |onnx - reference|" in line or "ronin.direction_span_s" in line]
    return picked or lines[-1:]


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--run", required=True, action="append",
                        help="training run folder; repeat for multi-stage training (the last one was exported)")
    parser.add_argument("--onnx", required=True)
    parser.add_argument("--eval", required=True)
    parser.add_argument("--baselines", required=True)
    parser.add_argument("--export-log", required=True)
    parser.add_argument("--command", action="append", default=[])
    cpu = platform.processor() or platform.machine()
    parser.add_argument("--hardware", default=f"{os.cpu_count()} CPU cores ({cpu}), no GPU")
    parser.add_argument("--notes", default="")
    parser.add_argument("--exported", default="",
                        help="which checkpoint was exported and why (default: the last stage's best validation loss)")
    parser.add_argument("--eval-title", default="Validation (`../shared/oxiod/splits/val.txt`, "
                                                "through `ronin evaluate` on the ONNX model)")
    parser.add_argument("--extra-eval", action="append", default=[], metavar="TITLE=JSON",
                        help="more evaluation tables (heading models: e.g. test_unseen=val.json)")
    parser.add_argument("--section", action="append", default=[], metavar="MARKDOWN",
                        help="a markdown file appended as its own section (e.g. the candidates tried, "
                             "the label synchronisation table)")
    parser.add_argument("--out", required=True)
    args = parser.parse_args()

    import onnxruntime as ort

    meta = ort.InferenceSession(args.onnx, providers=["CPUExecutionProvider"]).get_modelmeta().custom_metadata_map
    stages = [(run, _rows(os.path.join(run, "log.csv"))) for run in args.run]
    log = stages[-1][1]
    with open(os.path.join(args.run[-1], "config.toml"), encoding="utf-8") as handle:
        config_text = handle.read()
    model_eval = json.load(open(args.eval, encoding="utf-8"))
    baselines = json.load(open(args.baselines, encoding="utf-8"))
    export_lines = open(args.export_log, encoding="utf-8").read().strip().splitlines()
    best = min(log, key=lambda r: float(r["val_loss"])) if log else None
    seconds = sum(float(r["seconds"]) for _, rows in stages for r in rows)
    epochs = sum(len(rows) for _, rows in stages)
    arch = meta.get("ronin.architecture", "?")

    by_method: dict[str, dict[str, dict]] = {}
    for payload in (model_eval, baselines):
        for row in payload["sequences"]:
            by_method.setdefault(row["method"], {})[row["sequence"]] = row
    methods = [m for m in by_method if m.startswith("ronin")] + [m for m in ("pdr", "ndi") if m in by_method]
    sequences = list(next(iter(by_method.values())).keys())

    title = {"ionet": "IONet (the paper's competitor)"}.get(arch, f"RoNIN {arch.upper()}")
    lines = [f"# {title} (`{os.path.basename(args.onnx)}`)", ""]
    task = meta.get("ronin.task")
    what = {"heading": "per-frame (sin, cos) of the body heading",
            "polar": "each window's polar displacement: its length (m) and its change of walking direction (rad)"
            }.get(task, "2-D velocity (m/s)")
    frame = {"hacf": "the gravity-aligned world frame of the device orientation",
             "device": "no world frame at all",
             "device_heading": "the device-heading frame (each window turned about the vertical so that x is "
                               "the phone's own mean heading; the runtime turns the output back)",
             "device_heading_flip": "the device-heading frame, face-down windows by the flipped device"
             }.get(meta.get("ronin.frame", "hacf"), meta.get("ronin.frame"))
    inputs = ("raw device-frame gyro + acceleration" if meta.get("ronin.frame") == "device"
              else "world-frame gyro + acceleration")
    lines += [f"- Task: {task} - {what} in {frame}, from windows of {inputs}.",
              f"- Architecture: {arch}, {int(meta.get('ronin.parameters', 0)):,} parameters; window "
              f"{meta.get('ronin.window')} frames at {meta.get('ronin.sample_rate_hz')} Hz; default stride "
              f"{meta.get('ronin.stride')}; output timing `{meta.get('ronin.output_timing')}`.",
              f"- Training data: {meta.get('ronin.training_data')}.",
              f"- Training: {epochs} epochs in {len(stages)} stage(s), {seconds / 60:.0f} min of training on "
              f"{args.hardware}; exported: " + (args.exported or
                                                f"the best validation loss of the last stage, "
                                                f"{float(best['val_loss']):.4f} at its epoch {best['epoch']}")
              if best else "",
              f"- Export: {'; '.join(_export_summary(export_lines))}", ""]
    lines += ["## Reproduce", "", "```bash", *args.command, "```", ""]
    if meta.get("ronin.task") == "heading":
        extra = [item.split("=", 1) for item in args.extra_eval]
        tables = [(args.eval_title, model_eval)] + [
            (title, json.load(open(path, encoding="utf-8"))) for title, path in extra]
        alignments = {"recorded": "rotated into the tracker's world by the yaw the recording states "
                                  "(info.json `yaw_offset_rad`)",
                      "trajectory": "rotated by the trajectory alignment's rotation"}
        for title, payload in tables:
            how = sorted({r.get("heading_alignment") or "?" for r in payload["sequences"]})
            lines += [f"## {title}", "",
                      "Heading MSE of (sin, cos) and mean absolute angle error (deg), through `ronin evaluate`. "
                      "The network's heading is " + "; ".join(alignments.get(h, h) for h in how) + ". The "
                      "baseline is the paper's (Table 3): the device heading aligned to the body heading by one "
                      "yaw fitted on the first 5 s.", "",
                      "| sequence | network MSE | network MAE (deg) | baseline MSE | baseline MAE (deg) |",
                      "| --- | ---: | ---: | ---: | ---: |"]
            rows = payload["sequences"]
            for r in rows:
                lines.append(f"| {r['sequence']} | {r['heading_mse']:.3f} | {r['heading_mae_deg']:.1f} | "
                             f"{r['baseline_heading_mse']:.3f} | {r['baseline_heading_mae_deg']:.1f} |")
            mean = {k: sum(r[k] for r in rows) / len(rows) for k in
                    ("heading_mse", "heading_mae_deg", "baseline_heading_mse", "baseline_heading_mae_deg")}
            lines.append(f"| **mean** | **{mean['heading_mse']:.3f}** | **{mean['heading_mae_deg']:.1f}** | "
                         f"**{mean['baseline_heading_mse']:.3f}** | **{mean['baseline_heading_mae_deg']:.1f}** |")
            lines.append("")
        _finish(lines, stages, config_text, args)
        return
    lines += ["## Validation (`../shared/oxiod/splits/val.txt`, through `ronin evaluate` on the ONNX model)", "",
              "ATE / RTE in metres (component RMS, the paper's definition); alignment "
              f"`{model_eval['sequences'][0]['alignment'].split(':')[0]}` for every method.", ""]
    lines.append("| sequence | " + " | ".join(f"{m} ATE | {m} RTE" for m in methods) + " |")
    lines.append("| --- | " + " | ".join("---: | ---:" for _ in methods) + " |")
    for seq in sequences:
        cells = []
        for m in methods:
            row = by_method[m].get(seq)
            cells += [f"{row['ate_m']:.2f}", f"{row['rte_m']:.2f}"] if row else ["-", "-"]
        lines.append(f"| {seq} | " + " | ".join(cells) + " |")
    means = []
    for m in methods:
        rows = list(by_method[m].values())
        means += [f"**{sum(r[k] for r in rows) / len(rows):.2f}**" for k in ("ate_m", "rte_m")]
    lines.append("| mean | " + " | ".join(means) + " |")
    lines.append("")
    _finish(lines, stages, config_text, args)


_IMAGE = re.compile(r"(!\[[^\]]*\]\()([^)\s]+)(\))")


def inline_section(path: str, card_path: str) -> str:
    """A markdown file's text for inlining into the card at ``card_path``: its relative image
    links re-pointed from the file's folder to the card's (``placement_mix.png`` in
    ``models/notes/`` becomes ``notes/placement_mix.png`` in ``models/``)."""
    text = open(path, encoding="utf-8").read().strip()

    def repoint(match: re.Match) -> str:
        target = match.group(2)
        if "://" in target or target.startswith(("/", "#")):
            return match.group(0)
        moved = os.path.relpath(os.path.join(os.path.dirname(os.path.abspath(path)), target),
                                os.path.dirname(os.path.abspath(card_path)))
        return match.group(1) + moved.replace(os.sep, "/") + match.group(3)

    return _IMAGE.sub(repoint, text)


def _finish(lines: list[str], stages: list, config_text: str, args) -> None:
    for section in args.section:
        lines += [inline_section(section, args.out), ""]
    lines += ["## Training log", "", "| stage | epoch | train loss | val loss | lr | s |",
              "| --- | ---: | ---: | ---: | ---: | ---: |"]
    for run, rows in stages:
        for r in rows:
            lines.append(f"| {os.path.basename(os.path.normpath(run))} | {r['epoch']} | {float(r['train_loss']):.4f} | "
                         f"{float(r['val_loss']):.4f} | {float(r['lr']):.0e} | {float(r['seconds']):.0f} |")
    lines += ["", "## Resolved config (last stage)", "", "```toml", config_text.strip(), "```", ""]
    if args.notes:
        lines += ["## Limitations and notes", "", open(args.notes, encoding="utf-8").read().strip(), ""]
    with open(args.out, "w", encoding="utf-8") as handle:
        handle.write("\n".join(line for line in lines if line is not None) + "\n")
    print(args.out)


if __name__ == "__main__":
    main()
