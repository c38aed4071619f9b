"""The ROS interface of a cyl_arm worker, under every node and tool: topic, service and node
names, QoS, status keys and labels (`topics`), the loop's CDR wire format (`wire`), how a node
runs and spins (`spin`), and how parameters are spelled and found (`parameters`)."""
