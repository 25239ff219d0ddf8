# State of one belt-coupled parallel mechanism (Grand et al., sections 3-4).
# Crank angles: alpha1 = alpha - phi, alpha2 = alpha + phi.

string name                # "front" (dihedral, motors 1-2) or "rear" (shoulder incidence, motors 3-4)

float64 alpha              # rad, mean crank angle alpha = (alpha1 + alpha2) / 2, unwrapped
float64 alpha_dot          # rad/s, commanded d(alpha)/dt
float64 phi                # rad, half-phase angle phi = (alpha2 - alpha1) / 2
float64 phi_dot            # rad/s, commanded d(phi)/dt
float64 phi_desired        # rad, phase phi_d from the window's max |theta| (eq 8 inverse)

float64 theta              # rad, flapping angle of the commanded configuration (eq 4)
float64 theta_measured     # rad, flapping angle measured (wing encoder or motor angles)
float64 theta_desired      # rad, theta* sampled from the trajectory at this tick
float64 theta_dot_desired  # rad/s, d(theta*)/dt sampled from the trajectory

float64 lambda_distance    # m, distance A3-A4 lambda (eq 5)
float64 j_alpha            # 1, Jacobian d(theta)/d(alpha) (eq 10, corrected)
float64 j_phi              # 1, Jacobian d(theta)/d(phi) (eq 10, corrected)

# Validity margins: all must stay positive; each is the slack of one condition.
float64 root_margin        # m, L - 2 b |cos(alpha) sin(phi)|: the square root of eq 5 is real
float64 reach_margin       # m, 2 a - |L - lambda|: the asin of eq 4 exists
float64 monotonic_margin   # 1, 1 + j_phi: the motor-angle map can be inverted

bool singular              # |j_alpha| below the threshold: the paper's law divides by ~0 here
bool speed_saturated       # a motor speed limit clipped the command this tick
bool accel_saturated       # a motor acceleration limit clipped the command this tick
