# The simulated rig (SPEC §4). Every value can be overridden from a protocol's `sim:` block.
tapping:                   # amplitude vs gap: plugins/sim/tapping.py
  free_amplitude: 0.4 um
  touch_amplitude: 0.1 um  # at touch (gap 0): full contact; rig.yaml's A_CP is calibrated to it
  residual: 20 nm          # approached as the tip presses on
  bend: 135 nm             # the knee from the residual to the gap (A ≈ gap near 0.35 um)
  onset: 80 nm             # the fade into A0 (exactly A0 from a gap of ≈ 0.49 um)
  noise: 2 nm
  press_depth: 40 nm       # a tip presses this far into a free sphere, then rolls it ahead
  tap_nudge: 3 nm          # each new press nudges a free sphere away: a few nm per contact

force_noise: 1 nN

adhesion:
  model: dmt               # pull-off 2πRW (dmt) or 1.5πRW (jkr); a touching pair 2πR*W
  work: 0.07 J/m^2
  spread: 0.5              # ±50 % per sphere
  rolling_resistance: 0.01 # of the pull-off force
  friction: 0.2            # sphere–sphere sliding, Coulomb on the pair's DMT load 2πR*W
                           # (R* = R1R2/(R1+R2), W = √(W1W2); plugins/sim/contacts.py) plus
                           # the compression: nylon on nylon, static, 0.15–0.25 in handbook
                           # tables; no measurement on these microspheres is known to us
  contact_stiffness: 200 N/m # sphere–substrate, in series with the grip (plugins/sim/grip.py)
  snap_range: 30 nm

grip:
  friction: 0.6
  lateral_stiffness: 40 N/m
  stiffness: 1.9 N/m       # squeeze along x per contact (cantilever torsion + contact). SPEC §4:
                           # the slide at pull-off (the cantilevers' spring-back, 1.1 µN on
                           # 2 × 2.8 N/m ≈ 0.2 µm) raises a grip at h0 = 550 nm on R = 2.5 µm
                           # gripped to F0 = −1.2 µN by ≈ half the pull-off (the residual)
  contact_stiffness: 0.8 N/m # vertical, per tip–sphere contact (the sphere held by friction
                           # on a tip's flank yields along it). SPEC §4: in series with both
                           # cantilevers (5.6 N/m) and the substrate (200 N/m) the stage
                           # travels ≈ 0.9 µm to a 1.1 µN pull-off
  tip_adhesion: 20 nN      # a tip snapped onto the substrate stays bent by this

nanostage:
  readback_noise: 0.1 nm
  settle_time: 5 ms

piezotube:
  hysteresis: 0.10
  hysteresis_span: 1 um
  drift: 2 nm/s

sample_drift: 1 nm/s
microscope:
  sigma: 0.5 um            # one look; a longer look averages N frames: σ/√N

# The truth against what the supervisor is told (SPEC §7), at SPEC's figures: each true
# centre σ 0.3 um per axis off the protocol's map, each true radius within ±0.2 um of the
# map's, the sim's constants 3 % (σ) off rig.yaml's calibration. 0 gives the perfect map
# and calibration of the figures measured before the scene estimate, for comparison.
map_error:
  position: 0.3 um         # σ per axis (normal) of each true centre's x, y about the map's
  radius: 0.2 um           # each true radius uniform within ± this of the map's
calibration_spread: 0.03   # relative σ of β, k_n·S_n (per tip), tube hysteresis and gain

handle:
  mass: 0.2 kg
  damping: 2 N*s/m

operator:
  stiffness: 300 N/m
  damping: 8 N*s/m
  reaction_time: 0.3 s
  speed: 20 mm/s
  fine_speed: 1 mm/s       # lifting and placing: 0.5 µm/s at the nanostage
  grip_force: 1.2 uN       # |F_I + F_II| the operator squeezes to
  transport_height: 1.2 um # feel: the height kept above the pick-up height
  stack_clearance: 0.4 um  # feel, placing onto spheres: kept above the tallest sphere
  settle: 0.2 s

coarse_height: 2.5 um
coarse_clearance: 2 um

faults:                    # what `dualtip run --sim-fault KIND@TIME` injects (docs/faults.md)
  drift_rate: 200 nm/s     # amplitude_drift: offset added to both tips' amplitudes
  spike_force: 50 uN       # force_spike: on Tip I's deflection
  spike_duration: 5 ms

map_offsets: {}            # sphere id → [dx, dy]: the true centre off the protocol's map
