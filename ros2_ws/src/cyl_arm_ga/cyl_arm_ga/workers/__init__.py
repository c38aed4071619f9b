"""Episodes over ROS: the sim + smc worker processes, the pool that evaluates gain sets on
them, the runner of one episode, its recording into a bag, and the realtime loop."""
