# The two-layer pyramid of SPEC §5 on the simulated rig: four spheres of ∅ 5 µm on glass.
#
# First layer: a triangle of touching spheres around the pocket centre (0, 0), centres
# 2.898 µm from it at 90°, −30° and 210° (5.02 µm apart: 2R plus 20 nm, so that the
# placed spheres do not overlap; the simulator resolves the contacts). The gripper's tips
# face each other along x, so spheres 1 and 2 cannot be set down side by side along x: they
# touch along the 90°/−30° edge; sphere 2 is carried in from the far side (−60°).
# Sphere 3 is pushed by Tip I along +x (Tip I approaches from −x) into the notch that
# spheres 1 and 2 leave at 210°. In the pocket, sphere 4's tips (along x) sit 30° from the
# nearest first-layer sphere and clear it.
#
# Sphere 4 is carried in over the saddle between spheres 1 and 2 (its start lies on that
# line, at 30°): its bottom must pass R·√3 − R + R = 4.33 µm above the substrate there
# (plus the ≈ 0.25 µm it hangs below its pick-up height after the pull-off and the slide).
# The task asks for a transport height of 6 µm: at the pull-off the supervisor measures the
# residual force F_res and sets Eq. 10's spring to k_z = α_f·|F_res|/(6 µm − z_PO), so the
# sphere rides at z_D ≈ 6 µm whatever its adhesion (the stage, levelled 1.5 µm up for a
# stacking task, has 6.5 µm of lift), ≈ 1.4 µm over the saddle. It is placed onto the
# first layer (`place_on: spheres`) at the pocket's x–y and comes to rest in the pocket
# (centre 6.574 µm above the glass).
#
# Nanostage travel: each task's displacement is within ±25 µm, and so is their running
# sum (the stage is not re-centred between tasks): −8/+9.1, −2/−1.3, −4.5/−1.3, +5.9/+4.7 µm.
name: two-layer pyramid
rig: ../config/rig.yaml
sim: ../config/sim.yaml
seed: 1

scene:
  spheres:
    - {id: s1, position: [-8 um, 12 um], radius: 2.5 um}
    - {id: s2, position: [8.51 um, -11.841 um], radius: 2.5 um}
    - {id: s3, position: [-5.01 um, -1.449 um], radius: 2.5 um}
    - {id: s4, position: [10.392 um, 6 um], radius: 2.5 um}

tasks:
  - kind: pick_place
    sphere: s1
    target: [0 um, 2.898 um]
    feedback: assist
  - kind: pick_place
    sphere: s2
    target: [2.51 um, -1.449 um]
    feedback: assist
  - kind: push
    sphere: s3
    target: [-2.51 um, -1.449 um]
  - kind: pick_place
    sphere: s4
    target: [0 um, 0 um]
    feedback: assist
    place_on: spheres
    transport_height: 6 um
