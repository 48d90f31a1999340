# The two-layer pyramid of SPEC §5 on the simulated rig: four spheres of ∅ 5 µm on glass.
#
# The scene is the map, read off the microscope: the spheres are really a few hundred nm
# elsewhere. So only sphere 1's target is a point of the sample; the others are written
# relative to the spheres already placed and resolved, when each task starts, from the
# supervisor's scene estimate (where it measured and put them), not from the map.
#
# First layer: a triangle of touching spheres around the pocket centre (0, 0), centres
# 2.898 µm from it at 90°, −30° and 210° for equal radii (each pair's surfaces 20 nm apart:
# `gap`, so that placing a sphere beside another does not roll it aside). The gripper's
# tips face each other along x, so spheres 1 and 2 cannot be set down side by side along
# x: sphere 2 touches sphere 1 at 300° (the 90°/−30° edge), carried in from the far side.
# Sphere 3 is pushed by Tip I along +x (Tip I approaches from −x) on its own line into the
# notch spheres 1 and 2 leave at 210°: its target is where that line first brings it
# beside one of them (resolved again once Tip I's alignment has measured the line); on the
# map it lies level with sphere 2, so it ends touching both to the map's error. In the
# pocket, sphere 4's tips (along x) sit 30° from the nearest first-layer sphere and clear
# it.
#
# Sphere 4 is carried in over the saddle between spheres 1 and 2 (its start lies on that
# line, at 30°): its bottom must pass R·√3 − R + R = 4.33 µm above the substrate there
# (plus the ≈ 0.25 µm it hangs below its pick-up height after the pull-off and the slide).
# The task asks for a transport height of 6 µm: at the pull-off the supervisor measures the
# residual force F_res and sets Eq. 10's spring to k_z = α_f·|F_res|/(6 µm − z_PO), so the
# sphere rides at z_D ≈ 6 µm whatever its adhesion (the stage, levelled 1.5 µm up for a
# stacking task, has 6.5 µm of lift), ≈ 1.4 µm over the saddle. It is placed onto the
# first layer (`place_on: spheres`) in the pocket of the three (resolved
# from the scene estimate) and comes to rest there (centre ≈ 6.57 µm above the glass).
#
# Sphere 3 starts 1.5 µm short of its notch: a push amplifies Tip I's alignment error in y
# about e-fold every 1.5 µm, so it is kept short.
#
# Nanostage travel: each task's displacement is within ±25 µm, and so is their running
# sum (the stage is not re-centred between tasks): −8/+9.1, −2/−1.3, −3.5/−1.3, +6.8/+4.7 µm
# (on the map).
name: two-layer pyramid
rig: ../config/rig.yaml
sim: ../config/sim.yaml
seed: 1

scene:
  spheres:
    - {id: s1, position: [-8 um, 12 um], radius: 2.5 um}
    - {id: s2, position: [8.51 um, -11.841 um], radius: 2.5 um}
    - {id: s3, position: [-4.01 um, -1.449 um], radius: 2.5 um}
    - {id: s4, position: [10.392 um, 6 um], radius: 2.5 um}

tasks:
  - kind: pick_place
    sphere: s1
    target: [0 um, 2.898 um]
    feedback: assist
  - kind: pick_place
    sphere: s2
    target: {touching: s1, angle: 300 deg, gap: 20 nm}
    feedback: assist
  - kind: push
    sphere: s3
    target: {touching: [s1, s2], gap: 20 nm}
  - kind: pick_place
    sphere: s4
    target: {pocket: [s1, s2, s3]}
    feedback: assist
    place_on: spheres
    transport_height: 6 um
