"""What crosses the ROS graph, shared by every node of the system.

cdr.py        serialized messages read and written without rclpy's conversion
messages.py   the graph's messages <-> the core's plain numbers; the step clock
frames.py     headings <-> quaternions (REP-103), and a state as a controller receives it
qos.py        the QoS profiles of every topic
node.py       declared parameters, the Jazzy entry point, executors
parent.py     processes that end with the launcher that started them
"""
