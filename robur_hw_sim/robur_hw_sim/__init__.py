"""robur_hw_sim: the four brushless drives and the belt-coupled linkage, in lockstep sim time.

Pure core (no rclpy): ``drive`` (motor, gear, encoder, cascaded loop), ``linkage``
(Lagrangian of both mechanisms, where the motors sit), ``aero`` (quasi-steady strip
model in forward flight), ``thermal`` (I²R winding model), ``plant`` (the whole
plant, leapfrog integration, energy bookkeeping), ``faults`` (arming, watchdog,
trips, injected faults), ``scenario`` (crank feed-forward, tick loop), ``sizing``
(``python -m robur_hw_sim.sizing``). ROS shell: ``node.HwSimNode``.
"""
