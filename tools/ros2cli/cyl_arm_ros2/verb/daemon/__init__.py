"""Verbs of `ros2 daemon`, one module each."""
