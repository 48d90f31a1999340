# Feel the automatic substrate search under Tip I as a viscous drag on the handle's z,
# with the `viscous` coupling of the dualtip-damped-x plugin (see README.md).
name: coarse positioning with a viscous z
rig: ../../config/rig.yaml
sim: ../../config/sim.yaml
seed: 1

scene:
  spheres:
    - {id: s1, position: [0 um, 0 um], radius: 2.5 um}

tasks:
  - kind: pick_place
    sphere: s1
    target: [12 um, 4 um]
    couplings:
      coarse.lowerI.z: viscous
