# Pick one sphere and place it 12 µm away (SPEC §2), on the simulated rig.
name: pick and place one sphere
rig: ../config/rig.yaml
sim: ../config/sim.yaml
seed: 1

scene:
  spheres:
    - {id: s1, position: [0 um, 0 um], radius: 2.5 um}

tasks:
  - kind: pick_place
    sphere: s1
    target: [12 um, 4 um]
    feedback: assist
