"""Serialized (CDR) messages of the ROBUR 1 kHz path read without rclpy (``joint_state``)."""
