"""The executables of `ros2 run cyl_arm_ga`, one module each, thin over the library."""
