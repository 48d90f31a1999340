# The rig of the method (SPEC §1, §3). Units may be written; plain numbers are SI.
rate: 1 kHz

stages:
  motorized:          # carries Tip I, closed loop
    travel: [25 mm, 25 mm, 25 mm]
    resolution: 50 nm
    closed_loop: true
    max_step: 20 um
  manual:             # carries Tip II's piezotube, set by hand
    travel: [5 mm, 5 mm, 5 mm]
    resolution: 0.5 um
    closed_loop: false
    max_step: 5 mm
  piezotube:          # moves Tip II, open loop
    travel: [10 um, 10 um, 10 um]
    resolution: 0.1 nm
    closed_loop: false
    max_step: 50 nm
  nanostage:          # moves the sample holder, closed loop
    travel: [50 um, 50 um, 10 um]
    resolution: 0.1 nm
    closed_loop: true
    max_step: 50 nm

piezotube_model:     # Tip II's tube, as last calibrated; each run identifies it again (calibration)
  hysteresis: 0.10    # weight of the play: ±50 nm lag after a long excursion
  hysteresis_span: 1 um
  gain: 1.0           # tube metres per commanded metre
  creep: 2 nm/s       # the tube's creep speed after a move, direction unknown: the
                      # drifting fit's prior on Tip II (2/√3 nm/s per axis)
  compensate: true

calibration:         # coarse `calibrate`: the tube swept over the substrate, the nanostage as ruler
  enabled: true
  level: 150 nm       # gap the nanostage holds under Tip II
  leg: 1.5 um         # down, up, down: identifies spans up to 1.35 um
  speed: 5 um/s
  max_residual: 5 nm  # rms misfit beyond which rig.yaml's model is kept

cantilevers:
  I: {beta: 1e-6 m/V, k_n: 2.8 N/m, S_n: 8e-7 m/V}
  II: {beta: 1e-6 m/V, k_n: 2.8 N/m, S_n: 8e-7 m/V}

haptic:
  workspace: [80 mm, 80 mm, 55 mm]   # Omega.3 class: ∅160 × 110 mm
  force_limit: 3 N
  alpha_d: 5e-4                      # 1 mm of handle = 0.5 µm at the actuator

couplings:
  alpha_a: 3e6 N/m
  k_x: 10e6 N/m
  A_CP: 0.1 um
  k_y: 10e6 N/m
  alpha_f_feel: 2.0e6
  alpha_f_assist: 2.5e6
  k_z: 1e6 N/m

guide:
  points: 12
  spacing: 0.3 um
  window: [0.15, 0.70]
  estimator: drifting       # benchmarks/README 2026-12-16: the best on both tips (bench guide);
                           # known_radius (the map's radius, off by up to 0.2 µm) biased Tip I's y0
  on_line: 30 nm            # contact counts only this close to the grasp line
  height_sigma:             # σ of each tip's height as measured before exploring (the
    I: 5 nm                 # drifting fit's prior): Tip I the motorized readback averaged
    II: 20 nm               # once settled, Tip II the tube's commanded rise. Characterise a
                            # rig by repeated approach-retract cycles against the nanostage;
                            # these defaults are the simulated rig's (benchmarks/README).

alignment:
  h0: 550 nm
  approach_speed: 2 um/s
  detect_drop: 40 nm
  settle_time: 20 ms
  curve_speed: 0.5 um/s    # ... and slows down once the amplitude drops: the approach curve
  touch_force: 0.3 uN      # the approach presses the substrate this hard: amplitude curve + touch
  stack_level: 1.5 um      # before a place_on: spheres task: +1.5 µm of lift travel

pick_place:                # Table III events (F_ao = F_I + F_II against F0)
  record_time: 20 ms       # F_I0, F_II0 and the pick-up position averaged at grasp
  lift_force: 20 nN        # A → AB: F_ao this far below F0
  pull_off_jump: 100 nN    # AB → BC: F_ao rises this much within the window
  pull_off_window: 2 ms
  pull_off_stall: 100 nm   # AB → BC also when the lift goes this far past the deepest pull and
                           # F_ao falls no further (method §4's pull grows 1.1 µN in 0.9 µm: ≈ 120 nN)
  lost_force: 20 nN        # both |F_I|, |F_II| below: the sphere is lost
  detach_margin: 20 nm     # BC → CD above z_PO by this; E → EF below it by this
  transport_start: 0.5 um  # CD → D: horizontal travel since the pull-off
  place_drop: 100 nm       # D → DE: z below the transport height by this
  contact_tolerance: 10 nN # → F: F_ao back within this of F0 (vertical stop)
  samples: 2               # consecutive samples a level detector needs
  release_distance: 3 um   # each tip moves apart along y
  release_speed: 2 um/s
  k_z_range: [1e4 N/m, 1e7 N/m]  # k_z set from the residual for a task's transport_height

push:                      # push task: Tip I rolls the sphere along +x
  back_off: 1.5 um         # Tip I backs off along −x past the equator (R − contact radius + margin)
  overshoot: 0 nm          # push past the target by this; the goal is the touching geometry, and
                           # a sphere pushed on in a notch slides out of it
  touch_drop: 3 nm         # the amplitude this far below its rolling level (4.7 σ of a 10-sample
                           # window's mean): the sphere met another, the push stops (the touch)
  slide_drop: 1 nm         # a 30-sample window's mean this far below the rolling level (2.7 σ):
                           # the sphere slides round one it met obliquely (the press deepens 1.2-2 nm)
  overtravel: 4            # past a target relative to others, seek the touch for 4 σ of the target
                           # (sphere 3's radius errors run 1.2-1.4 × its σ: 4 σ covers ≈ 3 true σ)
  overtravel_limit: 0.5 um # ... at most this far; no touch felt by then: outcome "untouched"
  seek: 1                  # within 1 σ of such a target the screen asks to push slowly (push.seek):
                           # an oblique touch's small step takes ≈ 0.2 s to feel, the sphere slides meanwhile

survey:                    # stacking into a pocket: Tip I reads each support's top (= 2r on the substrate)
  speed: 10 um/s           # Tip I's moves between the tops (motorized stage, closed loop)
  clearance: 1 um          # travel this far above the highest top (+3σ); each descent starts this far above its top
  back_off: 1.5 um         # first along −x, away from the sphere Tip I was placed beside, then up
  touch_share: 0.5         # the descent stops at this share of A0: tapping the top, never pressing it (it would roll)
  average: 100 ms          # amplitude and readback averaged there (the gap through the tip's amplitude curve)
  settle: 50 ms            # after the stop, before averaging
  reach: 1 um              # this far below the top's 3σ with no touch: the survey fails (the sphere is elsewhere)

timeouts:                  # a phase group lasting longer fails the task (a fault: reset retries it)
  phase: 300 s             # any group not named below (a whole sphere by hand: < 5 min)
  groups: {grasp: 120 s, release: 60 s}

safety:
  force_limit: 3 N
  stale_after: 20 ms
  fault_ramp: 50 ms
  max_overruns: 5
  max_tip_force: 10 uN     # a 2.8 N/m cantilever bent by 3.6 µm: beyond any grip
  amplitude_excess: 50 nm  # 25 × the amplitude noise: the amplitude cannot exceed A0

scene_estimate:            # what the supervisor knows of the sample (SPEC §7)
  map_sigma: 0.3 um        # the protocol's map: centres read off the microscope, per axis
  map_radius_sigma: 0.2 um # ... and radii
  drift: 1 nm/s^0.5        # sample drift against the tips: an estimate's σ² grows by drift²·t
  registration: [0 um, 0 um, 0 um]  # sample-frame origin of the motorized stage (calibrated)
  tolerance: 150 nm        # a sphere ending further than this (x–y) from its target: misplaced
