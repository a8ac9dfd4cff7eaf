"""ONNX models: loading with their self-description, windowing, batched onnxruntime runs."""
