"""The benchmark's one self-contained page (``report.html``) and its SVG figures.

Everything is inline: CSS, the SVG figures and a few lines of script (zoom with the wheel, pan
by dragging, double-click to reset, click a legend entry to hide a method), so the page opens
offline and from an e-mail attachment. The figures are also written as ``plots/*.svg``.
"""

from __future__ import annotations

import html
import os
import zlib

import numpy as np

COLORS = ("#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2", "#17becf",
          "#bcbd22", "#7f7f7f")
GT_COLOR = "#111111"
MAX_POINTS = 4000   # per polyline: a 10-minute walk at 100 Hz keeps ~7 cm detail
NEAR_FACTOR = 1.0   # a prediction within this x the ground truth's extent of it sets the frame too
NEAR_MIN_M = 20.0
THRESHOLD_CAP_M = 30.0   # the threshold figures' x axis: a method that works is all under it


def _color(i: int) -> str:
    return COLORS[i % len(COLORS)]


def _points_m(xy: np.ndarray) -> str:
    """Polyline points in metres to the centimetre (at most ``MAX_POINTS`` of them)."""
    step = max(1, int(np.ceil(xy.shape[0] / MAX_POINTS)))
    pts = xy[::step]
    if pts.shape[0] and not np.array_equal(pts[-1], xy[-1]):
        pts = np.vstack([pts, xy[-1:]])
    return " ".join(f"{a:.2f},{b:.2f}" for a, b in pts)


def _beyond(xy: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """(N,) how far (m) each point lies outside the box [lo, hi] (0 inside)."""
    return np.linalg.norm(np.maximum(np.maximum(lo - xy, xy - hi), 0.0), axis=1)


def plot_frame(gt_xy: np.ndarray, preds: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray, list[bool]]:
    """(lo, hi) of the plotted region and, per prediction, whether it stays in it: the ground
    truth's box grown to hold every prediction that keeps within ``NEAR_FACTOR`` x the truth's
    extent (at least ``NEAR_MIN_M``) of it; a prediction that strays farther (NDI's drift) is
    clipped at the frame rather than shrinking the truth to a few pixels."""
    lo, hi = gt_xy.min(axis=0), gt_xy.max(axis=0)
    reach = max(NEAR_FACTOR * float(np.max(hi - lo)), NEAR_MIN_M)
    near = [bool(_beyond(p, lo, hi).max(initial=0.0) <= reach) for p in preds]
    kept = [gt_xy] + [p for p, ok in zip(preds, near) if ok]
    every = np.vstack(kept)
    return every.min(axis=0), every.max(axis=0), near


def ellipses_svg(label: str, color: str, xy: np.ndarray, sigma_xy: np.ndarray, rotation_deg: float,
                 every: int, corr_xy: np.ndarray | None = None) -> str:
    """SVG ellipses (metre coordinates) of 2 sigma about every ``every``-th of the (N, 2) positions
    ``xy``: the (N, 2) sigmas ``sigma_xy`` of the trajectory's own frame with their (N,) x-y
    correlations ``corr_xy`` (None: along its axes), turned by ``rotation_deg`` as the alignment
    turned the trajectory."""
    from ronin_cli.core.uncertainty import ellipse_axes

    at = np.arange(0, xy.shape[0], max(every, 1))
    major, minor, tilt = ellipse_axes(sigma_xy[at], None if corr_xy is None else corr_xy[at])
    out = []
    for n, k in enumerate(at):
        rx, ry = 2.0 * float(major[n]), 2.0 * float(minor[n])
        if not (np.isfinite(rx) and np.isfinite(ry)) or rx <= 0 or ry <= 0:
            continue
        cx, cy = float(xy[k, 0]), float(xy[k, 1])
        angle = rotation_deg + float(np.degrees(tilt[n]))
        out.append(f'<ellipse data-series="{html.escape(label)}" cx="{cx:.2f}" cy="{cy:.2f}" rx="{rx:.2f}" '
                   f'ry="{ry:.2f}" transform="rotate({angle:.1f} {cx:.2f} {cy:.2f})" fill="{color}" '
                   f'fill-opacity="0.08" stroke="{color}" stroke-opacity="0.5" stroke-width="0.6" '
                   'vector-effect="non-scaling-stroke"/>')
    return "".join(out)


def trajectory_svg(title: str, gt_xy: np.ndarray, preds: list[tuple[str, np.ndarray, str]],
                   size: int = 520, sigmas: dict[int, tuple] | None = None) -> str:
    """An SVG of the ground truth (black) and each (label, (N, 2) aligned xy in m, note) prediction,
    framed on the ground truth and the predictions near it (``plot_frame``; one that strays is
    clipped, a marker where it leaves), equal axes, positions to the centimetre, a scale bar;
    ``class="zoomable"`` for the page's zoom script. ``sigmas``: for the prediction at an index,
    (its (N, 2) position sigmas, the alignment's turn in deg, positions between ellipses[, (N,) x-y
    correlations]), drawn as 2-sigma ellipses."""
    lo, hi, near = plot_frame(gt_xy, [p for _, p, _ in preds])
    span = float(max(hi[0] - lo[0], hi[1] - lo[1], 1.0))
    pad = 0.05 * span
    scale = (size - 20) / (span + 2 * pad)
    ox, oy = lo[0] - pad, lo[1] - pad
    height = size - 20
    bar_m = float(10 ** np.floor(np.log10(span / 4))) if span > 4 else 1.0
    # metres -> pixels: x right, y up
    clip = f"frame-{zlib.crc32(title.encode()):08x}"   # one id per plot on the page
    to_px = f"matrix({scale:.6g} 0 0 {-scale:.6g} {-ox * scale:.6g} {height + oy * scale:.6g})"
    parts = [f'<svg class="zoomable" xmlns="http://www.w3.org/2000/svg" viewBox="0 0 {size} {size}" '
             f'width="{size}" height="{size}" role="img" aria-label="{html.escape(title)}">',
             f'<defs><clipPath id="{clip}"><rect x="0" y="0" width="{size}" height="{height}"/></clipPath></defs>',
             f'<rect x="0" y="0" width="{size}" height="{size}" fill="#fff"/>',
             f'<g class="plot" clip-path="url(#{clip})"><g transform="{to_px}">'
             f'<polyline data-series="ground truth" fill="none" stroke="{GT_COLOR}" '
             f'stroke-width="2" vector-effect="non-scaling-stroke" points="{_points_m(gt_xy)}"/>']
    markers = []
    frame_lo, frame_hi = np.array([ox, oy]), np.array([ox + size / scale, oy + height / scale])
    for i, (label, xy, _note) in enumerate(preds):
        if sigmas and i in sigmas:
            parts.append(ellipses_svg(label, _color(i), xy, *sigmas[i]))
        parts.append(f'<polyline data-series="{html.escape(label)}" fill="none" stroke="{_color(i)}" '
                     f'stroke-width="1.4" vector-effect="non-scaling-stroke" points="{_points_m(xy)}"/>')
        if not near[i]:
            out = np.flatnonzero(_beyond(xy, frame_lo, frame_hi) > 0)
            edge = np.clip(xy[max(int(out[0]) - 1, 0)] if out.size else xy[-1], frame_lo, frame_hi)
            far = float(_beyond(xy, gt_xy.min(axis=0), gt_xy.max(axis=0)).max())
            px, py = (edge[0] - ox) * scale, height - (edge[1] - oy) * scale
            markers.append(f'<circle data-series="{html.escape(label)}" data-clipped="{far:.0f}" cx="{px:.1f}" '
                           f'cy="{py:.1f}" r="5" fill="none" stroke="{_color(i)}" stroke-width="2"/>'
                           f'<text x="{min(px + 7, size - 150):.1f}" y="{max(py - 6, 12):.1f}" font-size="11" '
                           f'fill="{_color(i)}">{html.escape(label)} leaves the frame (up to {far:,.0f} m away)</text>')
    parts.append("</g></g>")
    parts += markers
    parts.append(f'<line x1="10" y1="{size - 8}" x2="{10 + bar_m * scale:.1f}" y2="{size - 8}" stroke="#000" '
                 f'stroke-width="2"/><text x="{14 + bar_m * scale:.1f}" y="{size - 4}" font-size="11">'
                 f'{bar_m:g} m</text>')
    parts.append("</svg>")
    return "".join(parts)


def threshold_svg(title: str, thresholds: np.ndarray, curves: dict[str, np.ndarray], labels: dict[str, str],
                  width: int = 460, height: int = 300) -> str:
    """The paper's figure: the fraction of sequences (y) whose error is under each threshold (x, m)."""
    left, bottom, top, right = 44, 36, 24, 12
    w, h = width - left - right, height - top - bottom
    xmax = float(thresholds[-1])

    def sx(v):
        return left + w * v / xmax

    def sy(v):
        return top + h * (1 - v)

    parts = [f'<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 {width} {height}" width="{width}" '
             f'height="{height}" role="img" aria-label="{html.escape(title)}">',
             f'<rect width="{width}" height="{height}" fill="#fff"/>',
             f'<text x="{width / 2}" y="15" text-anchor="middle" font-size="13">{html.escape(title)}</text>']
    for frac in (0, 0.25, 0.5, 0.75, 1.0):
        parts.append(f'<line x1="{left}" x2="{left + w}" y1="{sy(frac):.1f}" y2="{sy(frac):.1f}" stroke="#ddd"/>'
                     f'<text x="{left - 6}" y="{sy(frac) + 4:.1f}" text-anchor="end" font-size="10">{frac:g}</text>')
    for tick in np.linspace(0, xmax, 6):
        parts.append(f'<text x="{sx(tick):.1f}" y="{top + h + 14}" text-anchor="middle" font-size="10">'
                     f'{tick:.3g}</text>')
    parts.append(f'<text x="{left + w / 2}" y="{height - 4}" text-anchor="middle" font-size="11">'
                 f'threshold (m)</text>')
    for i, (method, fractions) in enumerate(curves.items()):
        pts = " ".join(f"{sx(t):.1f},{sy(f):.1f}" for t, f in zip(thresholds.tolist(), fractions.tolist()))
        parts.append(f'<polyline fill="none" stroke="{_color(i)}" stroke-width="1.8" points="{pts}"/>')
        parts.append(f'<rect x="{left + 8}" y="{top + 6 + 14 * i}" width="12" height="3" fill="{_color(i)}"/>'
                     f'<text x="{left + 24}" y="{top + 10 + 14 * i}" font-size="10">'
                     f'{html.escape(labels.get(method, method))}</text>')
    parts.append(f'<rect x="{left}" y="{top}" width="{w}" height="{h}" fill="none" stroke="#444"/></svg>')
    return "".join(parts)


def outage_svg(summary: list[dict], labels: dict[str, str], width: int = 460, height: int = 300) -> str:
    """RMS error (y, m) against the seconds between fixes (x), one line per fused method (dashed:
    the method unfused)."""
    left, bottom, top, right = 44, 36, 24, 12
    w, h = width - left - right, height - top - bottom
    methods = list(dict.fromkeys(s["method"] for s in summary))
    xmax = max(s["every_s"] for s in summary)
    ymax = max(max(s["fused_rms_m"], s["unfused_rms_m"]) for s in summary) * 1.1

    def sx(v):
        return left + w * v / xmax

    def sy(v):
        return top + h * (1 - v / ymax)

    parts = [f'<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 {width} {height}" width="{width}" '
             f'height="{height}" role="img" aria-label="outage">',
             f'<rect width="{width}" height="{height}" fill="#fff"/>',
             f'<text x="{width / 2}" y="15" text-anchor="middle" font-size="13">Position error between fixes</text>']
    for tick in np.linspace(0, ymax, 5):
        parts.append(f'<line x1="{left}" x2="{left + w}" y1="{sy(tick):.1f}" y2="{sy(tick):.1f}" stroke="#ddd"/>'
                     f'<text x="{left - 6}" y="{sy(tick) + 4:.1f}" text-anchor="end" font-size="10">{tick:.2g}</text>')
    for every in sorted({s["every_s"] for s in summary}):
        parts.append(f'<text x="{sx(every):.1f}" y="{top + h + 14}" text-anchor="middle" font-size="10">'
                     f'{every:g}</text>')
    parts.append(f'<text x="{left + w / 2}" y="{height - 4}" text-anchor="middle" font-size="11">'
                 f'seconds between fixes</text>')
    for i, method in enumerate(methods):
        mine = sorted((s for s in summary if s["method"] == method), key=lambda s: s["every_s"])
        fused = " ".join(f"{sx(s['every_s']):.1f},{sy(s['fused_rms_m']):.1f}" for s in mine)
        alone = " ".join(f"{sx(s['every_s']):.1f},{sy(s['unfused_rms_m']):.1f}" for s in mine)
        parts.append(f'<polyline fill="none" stroke="{_color(i)}" stroke-width="1.8" points="{fused}"/>'
                     f'<polyline fill="none" stroke="{_color(i)}" stroke-width="1" stroke-dasharray="4 3" '
                     f'points="{alone}"/>')
        parts.append(f'<rect x="{left + 8}" y="{top + 6 + 14 * i}" width="12" height="3" fill="{_color(i)}"/>'
                     f'<text x="{left + 24}" y="{top + 10 + 14 * i}" font-size="10">'
                     f'{html.escape(labels.get(method, method))} + fusion</text>')
    parts.append(f'<rect x="{left}" y="{top}" width="{w}" height="{h}" fill="none" stroke="#444"/></svg>')
    return "".join(parts)


_CSS = """
body{font-family:system-ui,-apple-system,Segoe UI,Roboto,sans-serif;margin:24px;color:#111;max-width:1200px}
table{border-collapse:collapse;margin:8px 0 20px}th,td{border:1px solid #ccc;padding:3px 8px;font-size:13px}
td.num{text-align:right;font-variant-numeric:tabular-nums}td.best{font-weight:700;background:#eef6ee}
.protocol{background:#f6f6f6;padding:8px 12px;border-left:3px solid #888;font-size:13px}
.seq{display:inline-block;vertical-align:top;margin:0 16px 24px 0}
.legend span{cursor:pointer;margin-right:10px;font-size:12px;user-select:none}.legend span.off{opacity:.3}
.figs svg{margin-right:16px}.failed{color:#a00;font-size:13px}
svg.zoomable{border:1px solid #ccc;cursor:grab;touch-action:none}
"""

_SCRIPT = """
(function(){
  document.querySelectorAll('svg.zoomable').forEach(function(svg){
    var vb0=svg.getAttribute('viewBox').split(' ').map(Number), vb=vb0.slice(), drag=null;
    function set(){svg.setAttribute('viewBox',vb.join(' '));}
    svg.addEventListener('wheel',function(e){e.preventDefault();
      var r=svg.getBoundingClientRect(), k=e.deltaY<0?0.8:1.25;
      var px=vb[0]+(e.clientX-r.left)/r.width*vb[2], py=vb[1]+(e.clientY-r.top)/r.height*vb[3];
      vb=[px-(px-vb[0])*k, py-(py-vb[1])*k, vb[2]*k, vb[3]*k]; set();},{passive:false});
    svg.addEventListener('pointerdown',function(e){drag=[e.clientX,e.clientY,vb[0],vb[1]];
      svg.setPointerCapture(e.pointerId);});
    svg.addEventListener('pointermove',function(e){if(!drag)return;var r=svg.getBoundingClientRect();
      vb[0]=drag[2]-(e.clientX-drag[0])/r.width*vb[2]; vb[1]=drag[3]-(e.clientY-drag[1])/r.height*vb[3]; set();});
    svg.addEventListener('pointerup',function(){drag=null;});
    svg.addEventListener('dblclick',function(){vb=vb0.slice(); set();});
  });
  document.querySelectorAll('.legend span').forEach(function(item){
    item.addEventListener('click',function(){
      var box=item.closest('.seq'), name=item.getAttribute('data-series'), off=item.classList.toggle('off');
      box.querySelectorAll('polyline[data-series], ellipse[data-series]').forEach(function(p){
        if(p.getAttribute('data-series')===name){p.style.display=off?'none':'';}});
    });
  });
})();
"""


def write_report(result, out_dir: str) -> str:
    """Write ``plots/*.svg`` and ``report.html`` for a ``BenchmarkResult``; returns the page's path."""
    from ronin_cli.benchmark import LABELS, table3_rows, threshold_curves
    from ronin_cli.report import ELLIPSE_EVERY_S

    plots = os.path.join(out_dir, "plots")
    os.makedirs(plots, exist_ok=True)
    labels = {m: LABELS.get(m, m) for m in result.methods}
    e = html.escape
    body = [f"<h1>ronin benchmark</h1><p class=\"protocol\"><b>Alignment:</b> {e(result.protocol['alignment_text'])}."
            f"<br><b>Metrics:</b> {e(result.protocol['metrics'])}.<br><b>Orientation:</b> "
            f"{e(str(result.protocol['orientation']))}; ground-truth clock sync: "
            f"{'on' if result.protocol['sync_gt'] else 'off'}; ran on {e(result.protocol['executor'])}.</p>"]
    body.append("<h2>Table 2: position error (m)</h2>")
    body.append(_table2_html(result, labels))
    heading = table3_rows(result)
    if heading:
        body.append("<h2>Table 3: body heading</h2><p>Against the ground truth's body heading; the "
                    "baseline is the device heading aligned on the first 5 s (the paper's).</p>")
        rows = "".join(
            f"<tr><td>{e(g)}</td><td>{e(network)}</td>"
            + "".join(f'<td class="num">{v}</td>' for v in (
                _f(entry["mse"], 4), _f(entry["mae"]), _f(entry["baseline_mse"], 4), _f(entry["baseline_mae"])))
            + "</tr>" for g, network, entry in heading)
        body.append("<table><tr><th>group</th><th>network</th><th>MSE (sin, cos)</th><th>MAE (deg)</th>"
                    f"<th>device MSE</th><th>device MAE (deg)</th></tr>{rows}</table>")
    failures = result.failures()
    if failures:
        body.append("<h2>Failed</h2><ul class=\"failed\">" + "".join(
            f"<li>{e(r['method'])} / {e(r['sequence'])}: {e(str(r['error']))}</li>" for r in failures) + "</ul>")
    figs = []
    for key, name in (("ate_m", "ATE"), ("rte_m", "RTE")):
        values = [r[key] for r in result.rows if not r.get("error")]
        top = float(np.nanpercentile(values, 95)) * 1.2 if values else 10.0
        thresholds = np.linspace(0, min(max(top, 1.0), THRESHOLD_CAP_M), 101)
        svg = threshold_svg(f"Fraction of sequences with {name} under a threshold", thresholds,
                            threshold_curves(result, key, thresholds), labels)
        with open(os.path.join(plots, f"threshold_{name.lower()}.svg"), "w", encoding="utf-8") as handle:
            handle.write(svg)
        figs.append(svg)
    body.append("<h2>Fraction of sequences under each error</h2><div class=\"figs\">" + "".join(figs) + "</div>")
    if result.outage:
        svg = outage_svg(result.outage, labels)
        with open(os.path.join(plots, "outage.svg"), "w", encoding="utf-8") as handle:
            handle.write(svg)
        body.append("<h2>Outages: error against the time between fixes</h2><p>Fixes taken from the ground truth "
                    "every N seconds (0.3 m of noise) and fused (filter and smoother); the RMS position error on "
                    "the frames more than 1 s from a fix, mean over the sequences; dashed: the same method unfused, "
                    "aligned on its first 5 m.</p><div class=\"figs\">" + svg + "</div>")
    body.append("<h2>Trajectories</h2><p>Aligned predictions and the ground truth (black); shaded, the "
                f"2-sigma ellipse of a model's position every {ELLIPSE_EVERY_S:g} s where it predicts its "
                "uncertainty. Wheel to zoom, drag to pan, double-click to reset; click a legend entry to hide a "
                "method.</p>")
    sequences = list(dict.fromkeys(n for names in result.groups.values() for n in names))
    for seq in sequences:
        preds: list[tuple[str, np.ndarray, str]] = []
        gt, legend = None, []
        sigmas: dict[int, tuple] = {}
        for method in result.methods:
            row = result.row(method, seq)
            stem = os.path.join(out_dir, "runs", method, seq.replace(os.sep, "_"))
            if row is None or row.get("error") or not os.path.exists(stem + ".npz"):
                legend.append(f'<span style="color:#999">{e(labels[method])}: failed</span>')
                continue
            with np.load(stem + ".npz") as z:
                if "sigma_xy_m" in z.files and z["time_s"].shape[0] > 1:
                    every = int(round(ELLIPSE_EVERY_S / max(float(np.median(np.diff(z["time_s"]))), 1e-3)))
                    sigmas[len(preds)] = (z["sigma_xy_m"], float(z["rotation_deg"]), every,
                                          z["corr_xy"] if "corr_xy" in z.files else None)
                preds.append((labels[method], z["pred_xy_m"], ""))
                if gt is None or z["gt_xy_m"].shape[0] > gt.shape[0]:
                    gt = z["gt_xy_m"]
            legend.append(f'<span data-series="{e(labels[method])}" style="color:{_color(len(preds) - 1)}">'
                          f'&#9632; {e(labels[method])} {row["ate_m"]:.2f} m</span>')
        if gt is None:
            continue
        svg = trajectory_svg(seq, gt, preds, sigmas=sigmas)
        with open(os.path.join(plots, f"{seq.replace(os.sep, '_')}.svg"), "w", encoding="utf-8") as handle:
            handle.write(svg)
        body.append(f'<div class="seq"><h3>{e(seq)}</h3><div class="legend">'
                    f'<span data-series="ground truth">&#9632; ground truth</span>{"".join(legend)}</div>{svg}</div>')
    page = ("<!DOCTYPE html><html lang=\"en\"><head><meta charset=\"utf-8\"><title>ronin benchmark</title>"
            f"<style>{_CSS}</style></head><body>{''.join(body)}<script>{_SCRIPT}</script></body></html>")
    path = os.path.join(out_dir, "report.html")
    tmp = path + ".tmp"
    with open(tmp, "w", encoding="utf-8") as handle:
        handle.write(page)
    os.replace(tmp, path)
    return path


def _f(value, digits: int = 2) -> str:
    return "-" if value is None else f"{value:.{digits}f}"


def _table2_html(result, labels: dict[str, str]) -> str:
    e = html.escape
    head = "".join(f"<th>{e(labels[m])}</th>" for m in result.methods)
    rows = []
    for group, names in result.groups.items():
        per = result.summary[group]
        for key, label in (("ate_m_mean", "ATE mean"), ("ate_m_median", "ATE median"),
                           ("rte_m_mean", "RTE mean"), ("rte_m_median", "RTE median")):
            values = [per[m][key] for m in result.methods]
            finite = [v for v in values if v is not None]
            best = min(finite) if finite else None
            cells = []
            for m, v in zip(result.methods, values):
                partial = v is not None and per[m]["n"] < per[m]["of"]
                text = _f(v) + (f" ({per[m]['n']}/{per[m]['of']})" if partial else "")
                cls = "num best" if v is not None and v == best else "num"
                cells.append(f'<td class="{cls}">{text}</td>')
            rows.append(f"<tr><td>{e(group)} ({len(names)})</td><td>{label}</td>{''.join(cells)}</tr>")
    return f"<table><tr><th>group</th><th>metric</th>{head}</tr>{''.join(rows)}</table>"
