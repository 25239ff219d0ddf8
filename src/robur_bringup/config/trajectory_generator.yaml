# robur_control trajectory_generator (DESIGN.md §4). SI units; angles in degrees where *_deg.
# flight_speed > 0 selects the Table 1 preset (robur_kinematics.table1, peak-to-peak reading,
# 4 Hz), overriding waveform, frequency and amplitudes; 0 flies the parameters below.
trajectory_generator:
  ros__parameters:
    use_sim_time: true
    control_period: 0.001       # s: the window grid (same as the controller's)
    sample_period: 0.005        # s, a multiple of control_period (Hermite in between)
    window_duration: 0.5        # s, at least one beat
    refresh_rate: 20.0          # Hz (node clock)
    geometry.a: 0.030
    geometry.b: 0.018
    geometry.L: 0.050
    incidence_gear_mode: direct
    incidence_gear_ratio: 1.0
    # Drive speed limit at the joint, as controller.yaml: (V_bus − R·i_rated)/(Ke·N) =
    # (14.8 − 1.0·2.03)/(0.0119·25) = 42.9 rad/s. Requests needing more are refused.
    max_motor_speed: 42.9       # rad/s
    max_phi_deg: 74.0
    waveform: quasi_sinusoid    # quasi_sinusoid (the mechanism's own stroke, eq 8) | sinusoid
                                # | fourier | spline | manoeuvre
    frequency: 4.0              # Hz
    dihedral_amplitude_deg: 20.0
    shoulder_incidence_amplitude_deg: 5.0
    dihedral_offset_deg: 0.0
    shoulder_incidence_offset_deg: 0.0
    incidence_phase_lead_deg: 90.0  # incidence ahead of the dihedral: nose-down on the downstroke
    fourier_dihedral_cos_deg: [0.0, 0.0]
    fourier_dihedral_sin_deg: [20.0, 3.0]
    fourier_incidence_cos_deg: [5.0, 0.0]
    fourier_incidence_sin_deg: [0.0, 0.0]
    spline_phases: [0.0, 0.3, 0.5, 0.8]
    spline_dihedral_deg: [0.0, 20.0, 0.0, -20.0]
    spline_incidence_deg: [0.0, 5.0, 0.0, -5.0]
    manoeuvre_file: ''
    manoeuvre_loop: false
    flight_speed: 0.0           # m/s
    blend_time: 0.5             # s
