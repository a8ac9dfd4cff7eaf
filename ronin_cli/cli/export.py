"""`ronin export`."""

from __future__ import annotations

import os

import click

from ronin_cli.cli.options import require_torch


@click.command(name="export")
@click.argument("checkpoint", type=click.Path(exists=True, dir_okay=False))
@click.option("-o", "--output", required=True, type=click.Path(), help="The .onnx file to write.")
@click.option("--training-data", default=None, help="Text for ronin.training_data (default: from the config).")
@click.option("--stride", type=click.IntRange(min=1), default=None,
              help="Default inference stride stored in the model (window-mean models such as the "
                   "ResNet and LSTM: window/40; the per-frame TCN: window/4).")
@click.option("--verify-on", "verify_log", type=click.Path(exists=True), default=None,
              help="Also compare ONNX and PyTorch on windows of this real IMU log.")
@click.option("--int8", "int8", is_flag=True,
              help="Write the int8 model (static QDQ: uint8 activations, int8 per-channel weights, "
                   "first and last layers fp32) to --output; needs --calibrate-on/--calibrate-list.")
@click.option("--calibrate-on", "calibrate_root", type=click.Path(exists=True, file_okay=False), default=None,
              help="Dataset folder of the calibration sequences (training data, never test data).")
@click.option("--calibrate-list", "calibrate_list", type=click.Path(exists=True, dir_okay=False), default=None,
              help="List file naming the calibration sequences under --calibrate-on.")
@click.option("--calibration-windows", type=click.IntRange(min=16), default=2000, show_default=True,
              help="Windows drawn (evenly over the sequences) for calibration.")
@click.option("--calibration-method", type=click.Choice(["minmax", "percentile", "entropy"]),
              default="percentile", show_default=True, help="How activation ranges are chosen.")
@click.option("--mobile", is_flag=True,
              help="Also write OUTPUT.ort (onnxruntime-mobile format) and OUTPUT.required_operators.config.")
@click.option("--direction-span", "direction_span_s", type=click.FloatRange(min=0.0, max=3600.0), default=None,
              metavar="SECONDS", help="Record the walking-direction fusion the model should run with "
                                      "(ronin.direction_span_s; `ronin predict --direction-span`). "
                                      "Default: none recorded (the network's own direction).")
@click.option("--mirror-average", is_flag=True,
              help="Export a velocity network as the mean of itself and its mirror image (the world "
                   "reflected y -> -y, as optim.mirror trains): less of its own noise, two network "
                   "runs per window.")
def export_command(checkpoint, output, training_data, stride, verify_log, int8, calibrate_root, calibrate_list,
                   calibration_windows, calibration_method, mobile, direction_span_s, mirror_average):
    """Export a training CHECKPOINT to a self-describing ONNX model (opset 17).

    A .pt checkpoint of `ronin train` (PyTorch), or a RIDI ridi.npz (scikit-learn, exported
    with onnx alone; checked against its numpy reference to 1e-3 m/s).

    Verifies onnxruntime against PyTorch (random inputs at two batch sizes, two lengths for
    sequence models, and real windows with --verify-on); refuses to write a model that differs
    by more than 1e-4. With --int8 the fp32 model is exported and checked first, then quantised.
    """
    import tempfile

    if int8 and not (calibrate_root and calibrate_list):
        raise click.BadParameter("--int8 needs --calibrate-on DATA and --calibrate-list LIST", param_hint="--int8")
    target = output
    staging = None
    if int8:  # the fp32 model first, in a temporary file beside the output
        staging = tempfile.mkdtemp(dir=os.path.dirname(os.path.abspath(output)) or ".")
        target = os.path.join(staging, "fp32.onnx")
    try:
        if checkpoint.endswith(".npz"):  # a RIDI model (scikit-learn): onnx only, no torch
            if mirror_average:
                raise click.BadParameter("is for the PyTorch velocity networks, not RIDI",
                                         param_hint="--mirror-average")
            from ronin_export.ridi_onnx import export_ridi

            windows = _device_heading_windows(verify_log) if verify_log else None
            report = export_ridi(checkpoint, target, training_data, stride, windows)
        else:
            require_torch("export")
            from ronin_export.onnx_export import export_checkpoint

            real = None
            if verify_log:
                from ronin_cli.core.features import model_inputs
                from ronin_cli.io import read_log

                real = model_inputs(read_log(verify_log), 100.0).features
            report = export_checkpoint(checkpoint, target, training_data, stride, real, mirror_average)
        for line in report.checks:
            click.echo(f"  {line}", err=True)
        click.echo(f"{target if not int8 else 'fp32'}: {report.architecture}, {report.parameters:,} parameters, "
                   f"max |onnx - reference| {report.max_abs_diff:.2e}", err=int8)
        if int8:
            from ronin_cli.evaluate import read_list
            from ronin_export.quantize import calibration_windows as windows_of
            from ronin_export.quantize import quantize_int8

            names = read_list(calibrate_list)
            data = windows_of(target, calibrate_root, names, calibration_windows)
            quant = quantize_int8(target, output, data, calibration_method,
                                  source=f"{os.path.basename(calibrate_list)} ({len(names)} sequences)")
            click.echo(f"{output}: {quant.size_bytes / 1e6:.2f} MB; {quant.description}")
    finally:
        if staging:
            import shutil

            shutil.rmtree(staging, ignore_errors=True)
    if direction_span_s is not None:
        from ronin_export.direction_span import set_direction_span

        set_direction_span(output, direction_span_s)
        click.echo(f"{output}: ronin.direction_span_s = {direction_span_s:g}", err=True)
    if mobile:
        from ronin_export.quantize import convert_to_ort

        click.echo(f"{convert_to_ort(output)}: onnxruntime-mobile (ORT format)")


def _device_heading_windows(log_path: str, window: int = 200, count: int = 16):
    """``count`` windows of a real log in the device-heading frame, at 100 Hz (export checks)."""
    import numpy as np

    from ronin_cli.core.features import model_inputs
    from ronin_cli.core.input_frames import model_windows
    from ronin_cli.io import read_log

    inputs = model_inputs(read_log(log_path), 100.0)
    n = inputs.features.shape[0]
    if n < window:
        return None
    starts = np.linspace(0, n - window, count).astype(np.int64)
    return model_windows(inputs.features, starts, window, "device_heading", inputs.quat_wxyz)

