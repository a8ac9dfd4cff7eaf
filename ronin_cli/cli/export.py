"""`ronin export`."""

from __future__ import annotations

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
    if int8 and not (calibrate_root and calibrate_list):
        raise click.BadParameter("--int8 needs --calibrate-on DATA and --calibrate-list LIST", param_hint="--int8")
    if mirror_average and checkpoint.endswith(".npz"):
        raise click.BadParameter("is for the PyTorch velocity networks, not RIDI", param_hint="--mirror-average")
    if not checkpoint.endswith(".npz"):
        require_torch("export")
    from ronin_export.pipeline import ExportOptions, Int8Options, export_model

    quantize = Int8Options(calibrate_root, calibrate_list, calibration_windows, calibration_method) if int8 else None
    options = ExportOptions(training_data=training_data, stride=stride, verify_log=verify_log, int8=quantize,
                            mobile=mobile, direction_span_s=direction_span_s, mirror_average=mirror_average)
    for line in export_model(checkpoint, output, options, log=lambda msg: click.echo(msg, err=True)):
        click.echo(line)
