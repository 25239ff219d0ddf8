# Mechanism state published by the controller at each control tick.
std_msgs/Header header     # stamp = the control tick the state was computed for

string mode                # control law in force: "redundant", "paper" or "rest"
MechanismState front       # dihedral mechanism (motors 1 and 2)
MechanismState rear        # shoulder-incidence mechanism (motors 3 and 4)
