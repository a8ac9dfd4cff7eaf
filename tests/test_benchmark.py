"""``ronin benchmark``: tables, resume, failures, executors (serial, processes, Dask) and the report
in a real headless browser."""

import json
import os
import re
import shutil
import subprocess

import numpy as np
import pytest
from click.testing import CliRunner

from ronin_cli.benchmark import method_spec, run_benchmark, threshold_curves
from ronin_cli.cli import cli
from ronin_cli.executors import Executor
from ronin_cli.simulate import SimConfig, simulate_walk, write_sequence

ARTEFACTS = os.path.join(os.path.dirname(os.path.abspath(__file__)), "artefacts")


@pytest.fixture(scope="module")
def dataset(tmp_path_factory):
    root = tmp_path_factory.mktemp("bench")
    for i in range(3):
        seq = simulate_walk(SimConfig(duration_s=40.0, rate_hz=100.0, seed=70 + i))
        write_sequence(seq, str(root), f"walk{i}", csv=False)
    (root / "broken").mkdir()
    (root / "broken" / "data.hdf5").write_bytes(b"not an hdf5 file")
    (root / "seen.txt").write_text("walk0\nwalk1\n")
    return root


def _specs(*names):
    return [method_spec(n) for n in names]


def test_tables_failures_and_resume(dataset, tmp_path):
    out = tmp_path / "out"
    groups = {"seen": ["walk0", "walk1"], "unseen": ["walk2", "broken"]}
    run_benchmark(str(dataset), groups, _specs("pdr", "ndi", "resnet"), str(out))
    assert {p.name for p in out.iterdir()} >= {"results.json", "table.md", "report.html", "plots", "runs"}
    payload = json.loads((out / "results.json").read_text())
    assert payload["summary"]["unseen"]["pdr"]["n"] == 1 and payload["summary"]["unseen"]["pdr"]["failed"] == ["broken"]
    assert {f["sequence"] for f in payload["failed"]} == {"broken"}
    rows = {(r["method"], r["sequence"]): r for r in payload["rows"]}
    ate = [rows[(m, "walk0")]["ate_m"] for m in ("pdr", "ndi", "resnet")]
    assert np.isfinite(ate).all()
    table = (out / "table.md").read_text()
    assert "| group | metric | PDR | NDI | RoNIN ResNet |" in table
    assert "Alignment: every method's trajectory is rotated" in table
    seen_ate = [payload["summary"]["seen"][m]["ate_m_mean"] for m in ("pdr", "ndi", "resnet")]
    best = f"**{min(seen_ate):.2f}**"
    row = next(ln for ln in table.splitlines() if ln.startswith("| seen (2) | ATE mean |"))
    assert best in [c.strip() for c in row.split("|")]
    assert "(1/2)" in table and "broken" in table                         # counted, listed
    assert (out / "plots" / "walk0.svg").exists() and (out / "plots" / "threshold_ate.svg").exists()
    # the ResNet predicts its uncertainty: its sigmas are kept and drawn as ellipses, PDR's are not
    with np.load(out / "runs" / "resnet" / "walk0.npz") as z:
        sigma = z["sigma_xy_m"]
        assert sigma.shape == z["pred_xy_m"].shape and np.all(sigma >= 0) and np.all(sigma[-1] > sigma[1])
    with np.load(out / "runs" / "pdr" / "walk0.npz") as z:
        assert "sigma_xy_m" not in z.files
    walk0 = (out / "plots" / "walk0.svg").read_text()
    assert '<ellipse data-series="RoNIN ResNet"' in walk0 and '<ellipse data-series="PDR"' not in walk0
    # every scored trajectory and its ground truth as TUM, for evo: the same points the ATE is taken on
    from ronin_cli.core.metrics import position_metrics
    from ronin_cli.io.trajectory_formats import read_tum

    t0, pred = read_tum(str(out / "runs" / "pdr" / "walk0.tum"))
    t1, truth = read_tum(str(out / "runs" / "groundtruth" / "walk0.tum"))
    assert t0 == t1 and pred.time_s.shape == truth.time_s.shape
    again_ate = position_metrics(pred.time_s, pred.pos_m[:, :2], truth.pos_m[:, :2]).ate_m
    assert again_ate == pytest.approx(rows[("pdr", "walk0")]["ate_m"], rel=1e-4)
    assert "length_ratio_median" in payload["summary"]["seen"]["pdr"]
    # --resume: only the failed tasks are run again, and the outputs are the same
    seen = []
    again = run_benchmark(str(dataset), groups, _specs("pdr", "ndi", "resnet"), str(out), resume=True,
                          on_start=lambda todo, done: seen.append((todo, done)))
    assert seen == [(3, 9)] and again.skipped == 9
    assert json.loads((out / "results.json").read_text())["rows"] == payload["rows"]
    # a method whose model file changed is run again
    model = tmp_path / "resnet_copy.onnx"
    import shutil

    from ronin_cli.shipped import shipped_model_path

    shutil.copyfile(shipped_model_path("resnet"), model)
    specs = [method_spec("pdr"), method_spec(f"mine={model}")]
    run_benchmark(str(dataset), {"seen": ["walk0"]}, specs, str(out / "changed"))
    os.utime(model, ns=(1, 1))
    counts = []
    run_benchmark(str(dataset), {"seen": ["walk0"]}, specs, str(out / "changed"), resume=True,
                  on_start=lambda todo, done: counts.append((todo, done)))
    assert counts == [(1, 1)]


def test_threshold_curve_counts_failures_as_never_under(dataset, tmp_path):
    result = run_benchmark(str(dataset), {"all": ["walk0", "broken"]}, _specs("pdr"), str(tmp_path / "o"))
    thresholds = np.array([0.0, 1e9])
    assert threshold_curves(result, "ate_m", thresholds)["pdr"].tolist() == [0.0, 0.5]


def test_executors_give_identical_results(dataset, tmp_path):
    groups = {"seen": ["walk0", "walk1", "walk2"]}
    specs = _specs("pdr", "resnet")
    serial = run_benchmark(str(dataset), groups, specs, str(tmp_path / "serial"))
    local = run_benchmark(str(dataset), groups, specs, str(tmp_path / "jobs"), executor=Executor(jobs=2))
    key = ("ate_m", "rte_m", "pred_length_m")
    assert [[r[k] for k in key] for r in serial.rows] == [[r[k] for k in key] for r in local.rows]
    pytest.importorskip("dask.distributed")
    cluster = run_benchmark(str(dataset), groups, specs, str(tmp_path / "dask"),
                            executor=Executor(scheduler="local:2"))
    assert [[r[k] for k in key] for r in serial.rows] == [[r[k] for k in key] for r in cluster.rows]


def test_cli_benchmark_and_group_parsing(dataset, tmp_path):
    out = tmp_path / "cli"
    result = CliRunner().invoke(cli, ["benchmark", "--gt", str(dataset), "--group", f"seen={dataset / 'seen.txt'}",
                                      "--group", "unseen=walk2", "--method", "pdr", "-o", str(out), "-q"])
    assert result.exit_code == 0, result.output
    assert "| seen (2) | ATE mean |" in result.output and "| unseen (1) | RTE median |" in result.output
    bad = CliRunner().invoke(cli, ["benchmark", "--gt", str(dataset), "--group", "seen", "-o", str(out)])
    assert bad.exit_code != 0 and "NAME=LIST" in bad.output
    twice = CliRunner().invoke(cli, ["benchmark", "--gt", str(dataset), "--group", "a=walk0",
                                     "--method", "pdr", "--method", "pdr", "-o", str(out)])
    assert twice.exit_code != 0 and "named twice" in twice.output


_PROBE = """<script>
(function(){
  var errors=[];
  window.addEventListener('error',function(e){errors.push(String(e.message));});
  var original=console.error;
  console.error=function(){errors.push([].join.call(arguments,' '));original.apply(console,arguments);};
  window.addEventListener('load',function(){
    var svg=document.querySelector('svg.zoomable'), before=svg.getAttribute('viewBox');
    var box=svg.getBoundingClientRect();
    var gt=svg.querySelector('polyline[data-series="ground truth"]').getBoundingClientRect();
    var fill=Math.max(gt.width/box.width, gt.height/box.height);
    var clipped=Array.prototype.map.call(svg.querySelectorAll('circle[data-clipped]'),
      function(c){return c.getAttribute('data-series');});
    svg.dispatchEvent(new WheelEvent('wheel',{deltaY:-100,clientX:50,clientY:50,bubbles:true,cancelable:true}));
    var item=document.querySelector('.seq .legend span[data-series="PDR"]'); item.click();
    var hidden=document.querySelector('.seq polyline[data-series="PDR"]').style.display;
    document.body.setAttribute('data-probe', JSON.stringify({errors:errors,
      zoomed: svg.getAttribute('viewBox')!==before,
      hidden: hidden, fill: fill, clipped: clipped, tables: document.querySelectorAll('table').length,
      svgs: document.querySelectorAll('svg').length, trajectories: document.querySelectorAll('svg.zoomable').length}));
  });
})();
</script>"""


def _chromium() -> str | None:
    for name in ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable"):
        path = shutil.which(name)
        if path:
            return path
    return None


def test_report_in_a_headless_browser(dataset, tmp_path):
    browser = _chromium()
    if browser is None:
        pytest.skip("no Chromium on this machine (CI installs it: apt-get install chromium)")
    out = tmp_path / "report"
    run_benchmark(str(dataset), {"seen": ["walk0", "walk1"], "unseen": ["walk2"]}, _specs("pdr", "ndi"), str(out))
    page = (out / "report.html").read_text()
    assert "http://" not in page.replace('xmlns="http://www.w3.org/2000/svg"', "")   # nothing to fetch
    assert "https://" not in page
    probed = tmp_path / "probed.html"
    probed.write_text(page.replace("<head>", "<head>" + _PROBE, 1))
    flags = ["--headless", "--no-sandbox", "--disable-gpu", "--no-first-run", "--disable-extensions",
             "--user-data-dir=" + str(tmp_path / "profile")]
    dom = subprocess.run([browser, *flags, "--virtual-time-budget=5000", "--dump-dom", probed.as_uri()],
                         capture_output=True, text=True, timeout=120)
    match = re.search(r'data-probe="([^"]*)"', dom.stdout)
    assert match, dom.stderr[-2000:]
    probe = json.loads(match.group(1).replace("&quot;", '"'))
    assert probe["errors"] == []
    # framed on the ground truth: NDI's drift is clipped with a marker, not allowed to shrink the truth
    assert probe["fill"] > 0.5, probe
    # Table 2, and Table 3 (the simulated walks have a body heading: the device-heading baseline)
    assert probe["tables"] == 2 and "Table 3: body heading" in page
    assert probe["trajectories"] == 3 and probe["svgs"] == 5   # 3 walks + 2 threshold figures
    assert probe["zoomed"] and probe["hidden"] == "none"
    os.makedirs(ARTEFACTS, exist_ok=True)
    shot = os.path.join(ARTEFACTS, "benchmark_report.png")
    subprocess.run([browser, *flags, "--window-size=1280,2400", f"--screenshot={shot}", (out / "report.html").as_uri()],
                   capture_output=True, timeout=120, check=True)
    assert os.path.getsize(shot) > 10_000


def test_predict_many_logs_into_a_folder_with_jobs(dataset, tmp_path):
    logs = [str(dataset / f"walk{i}" / "data.hdf5") for i in range(3)]
    serial = CliRunner().invoke(cli, ["predict", *logs, "-o", str(tmp_path / "a"), "--method", "pdr", "-q"])
    assert serial.exit_code == 0, serial.output
    parallel = CliRunner().invoke(cli, ["predict", *logs, "-o", str(tmp_path / "b"), "--method", "pdr",
                                        "--jobs", "2", "-q"])
    assert parallel.exit_code == 0, parallel.output
    for i in range(3):   # named by the sequence folder; identical whatever the executor
        assert (tmp_path / "a" / f"walk{i}.csv").read_bytes() == (tmp_path / "b" / f"walk{i}.csv").read_bytes()
    broken = CliRunner().invoke(cli, ["predict", logs[0], str(dataset / "broken"), "-o", str(tmp_path / "c"),
                                      "--method", "pdr", "-q"])
    assert broken.exit_code != 0 and "FAILED" in broken.output and "1 of 2" in broken.output
    assert (tmp_path / "c" / "walk0.csv").exists()
    clash = CliRunner().invoke(cli, ["predict", logs[0], str(dataset / "walk0"), "-o", str(tmp_path / "d")])
    assert clash.exit_code != 0 and "both write walk0.csv" in clash.output


def test_evaluate_list_with_jobs_matches_serial(dataset, tmp_path):
    from ronin_cli.evaluate import evaluate_dataset
    from ronin_cli.predict import PredictConfig

    config = PredictConfig(method="pdr", heading="off")
    names = ["walk0", "broken", "walk1"]
    serial = evaluate_dataset(str(dataset), names, config, "first5m")
    jobs = evaluate_dataset(str(dataset), names, config, "first5m", executor=Executor(jobs=2))
    assert [r.row() for r in serial.results] == [r.row() for r in jobs.results]
    assert [s for s, _ in jobs.failures] == ["broken"]


def test_trajectory_plot_is_framed_on_the_truth_and_clips_a_diverging_method():
    from ronin_cli.html_report import trajectory_svg

    t = np.linspace(0, 60, 601)
    gt = np.column_stack([np.cos(t / 10) * 12, np.sin(t / 10) * 8])            # a 24 x 16 m loop
    near = gt + 0.8
    drift = np.column_stack([t ** 2 * 0.5, t * 3.0])                            # 1,800 m away by the end
    svg = trajectory_svg("walk", gt, [("ResNet", near, ""), ("NDI", drift, "")])
    matrix = [float(v) for v in re.search(r'transform="matrix\(([^)]*)\)"', svg).group(1).split()]
    scale = matrix[0]
    assert scale * 24.0 > 0.6 * 520                                             # the truth fills the plot
    far = float(np.linalg.norm(np.maximum(drift - gt.max(axis=0), 0), axis=1).max())   # beyond the truth's box
    assert re.findall(r'<circle data-series="([^"]+)" data-clipped="(\d+)"', svg) == [("NDI", f"{far:.0f}")]
    gt_points = re.search(r'data-series="ground truth"[^>]*points="([^"]+)"', svg).group(1).split()
    assert all(len(p.split(",")[0].split(".")[1]) == 2 for p in gt_points[:5])   # centimetres
    assert f"NDI leaves the frame (up to {far:,.0f} m away)" in svg


def test_the_report_draws_two_sigma_ellipses_turned_as_the_walk_was():
    from ronin_cli.html_report import ellipses_svg

    xy = np.column_stack([np.arange(30.0), np.zeros(30)])
    sigma = np.column_stack([np.full(30, 0.5), np.full(30, 1.5)])
    svg = ellipses_svg("ResNet", "#123456", xy, sigma, 30.0, every=10)
    found = re.findall(r'cx="([\d.]+)" cy="[\d.]+" rx="([\d.]+)" ry="([\d.]+)" transform="rotate\(([\d.]+) ', svg)
    assert found == [(f"{x:.2f}", "1.00", "3.00", "30.0") for x in (0, 10, 20)]
    assert ellipses_svg("x", "#000", xy[:2], np.full((2, 2), np.nan), 0.0, every=1) == ""
    # correlated x and y errors: the ellipse lies along the diagonal, its axes the covariance's
    tilted = ellipses_svg("ResNet", "#123456", xy, np.ones((30, 2)), 30.0, every=10, corr_xy=np.full(30, 0.6))
    found = re.findall(r'rx="([\d.]+)" ry="([\d.]+)" transform="rotate\(([\d.]+) ', tilted)
    assert found[0] == (f"{2 * np.sqrt(1.6):.2f}", f"{2 * np.sqrt(0.4):.2f}", "75.0")


def test_benchmark_outage_table_and_plot(dataset, tmp_path):
    out = tmp_path / "outage"
    result = CliRunner().invoke(cli, ["benchmark", "--gt", str(dataset), "--group", "a=walk0,walk1",
                                      "--method", "pdr", "--method", "ndi", "--outage", "10,20", "-o", str(out), "-q"])
    assert result.exit_code == 0, result.output
    assert "Outages: fixes from the ground truth every N seconds" in result.output
    summary = json.loads((out / "outage.json").read_text())["summary"]
    assert [(s["method"], s["every_s"]) for s in summary] == [("pdr", 10.0), ("pdr", 20.0)]   # NDI left out
    assert all(s["fused_rms_m"] < s["unfused_rms_m"] for s in summary)
    assert (out / "plots" / "outage.svg").exists() and "Outages" in (out / "report.html").read_text()
    bad = CliRunner().invoke(cli, ["benchmark", "--gt", str(dataset), "--group", "a=walk0", "--method", "pdr",
                                   "--outage", "ten", "-o", str(out)])
    assert bad.exit_code != 0 and "--outage" in bad.output
