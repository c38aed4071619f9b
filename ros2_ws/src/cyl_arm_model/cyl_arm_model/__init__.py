"""The arm's dynamics and parameters (`dynamics`), ROS-free: the model the plant integrates and
the controller's nominal model are the same equations."""
