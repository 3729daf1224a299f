"""Using a trained run: inference backends (eager, compiled, ONNX Runtime), ONNX export, inference
on datasets and raw IMU streams (infer.py, streaming.py), and trajectory export for evo (TUM/CSV)."""
