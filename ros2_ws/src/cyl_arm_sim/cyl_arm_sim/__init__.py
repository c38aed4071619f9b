"""The plant: the 3-DOF cylindrical (RPP) arm integrated in sampled time, its scenarios and
its simulator node."""
