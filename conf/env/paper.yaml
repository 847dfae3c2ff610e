# Simulation timing (the paper's timing table), terrain and regolith.
backend: batched             # batched (C-threaded, training default) | composer (reference)
physics_timestep: 0.002      # s (timing table)
control_timestep: 0.02       # s, 50 Hz (timing table)
episode_steps: 400           # control steps = 8.0 s (timing table)
gravity: 1.62                # m/s^2, lunar
slope: 8.0                   # deg, steepest slope; randomization=paper samples [0, slope]
slope_azimuth: 0.0           # deg, downhill direction relative to the robot's heading
protrusions:
  max_count: 12              # protrusion geoms compiled into the arena
  count: 6                   # protrusions placed per episode (randomization may resample)
  radius: [0.04, 0.12]       # m, sphere radius range
  height_fraction: [0.3, 0.7]  # visible cap height / radius
  placement_radius: 1.2      # m, around the touchdown point, in the slope plane
soil:                        # regolith, from the paper's soil table (docs/formulation.md)
  internal_friction_angle: 35.0      # deg, phi. Table value missing: typical lunar 30-50
  interface_friction: 0.4119         # delta / phi: the pad slides at mu = tan(delta), its interface
                                     # friction angle (0.5-0.9 phi for metal on sand, Potyondy 1961);
                                     # identified on TC1+TC2 at the search's 0.4 bound (docs/formulation.md)
  # The nominal soil (randomization=paper draws the table's range): identified on TC1 and TC2
  # (experiments/identify.py) within the soil table's 840-2800 kPa/m.
  stiffness_modulus: 1881.2948       # kPa/m, equivalent stiffness modulus
  damping_ratio: 0.1937              # contact damping ratio (not in the paper)
  impedance: 0.6                     # MuJoCo solimp d (constant): contact is linear in depth
  # Plastic compaction in series with that elastic contact (docs/formulation.md, "Regolith
  # that compacts"): below the yield pressure the soil is the elastic contact above; above it
  # the pad sinks against the yield, which grows with the sinkage (the surface layer densifies),
  # plus a viscous resistance, and the sinkage stays.
  compaction:                        # identified with the rest (docs/studies/compacting_regolith.md)
    enabled: true
    yield_pressure: 17.6194          # kPa on the pad area: where the surface layer starts to compact
    hardening: 2618.7018             # kPa/m: the yield's growth with sinkage (a bearing capacity
                                     # that rises as the loose top ~5 cm densify)
    viscosity: 24.5627               # kPa s/m: the rate-dependent part of its resistance
    max_sinkage: 0.1                 # m, the slide's stop (never reached in a landing)
solver:
  # Elliptic cone: with the pyramidal one the contact's normal stiffness scales with friction
  # (4.5x the soil table's at a 30 deg friction angle, 1.0x at 45 deg); elliptic gives the
  # table's stiffness at every friction. noslip: without it the robot creeps down 8 deg at
  # 16-21 mm/s; 3 iterations give the slip of 10 (0.05-0.2 mm in 4 s) at less cost. Both
  # measured in docs/formulation.md ("Regolith contact").
  cone: elliptic
  iterations: 50
  ls_iterations: 20
  noslip_iterations: 3
  impratio: 100              # friction rows 100x stiffer than normal ones: the noslip pass then
                             # holds a loaded stance at the table's stiffness (formulation.md)
  integrator: Euler          # the only integrator for which MuJoCo's position actuator is
                             # exactly clip(kp e - kd qdot, +-limit) each physics step
divergence_velocity: 100.0   # m/s or rad/s: any |qvel| above this ends the episode as physics
