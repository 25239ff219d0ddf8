# Mechanism state published by the controller at each control tick.
std_msgs/Header header     # stamp = the control tick the state was computed for

string mode                # in force: "redundant" or "paper" (the law), "rest", or "hold" (drives disarmed)
MechanismState front       # dihedral mechanism (motors 1 and 2)
MechanismState rear        # shoulder-incidence mechanism (motors 3 and 4)
