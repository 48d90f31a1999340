# Feel the automatic substrate search under Tip I as a viscous drag on the handle's z
# (the `viscous` coupling), and let the supervisor release the placed sphere once it has
# settled instead of waiting for the operator (the `auto_release` detector); both come from
# the dualtip-damped-x plugin (see README.md).
name: pick and place with a viscous z and an automatic release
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
    detectors:
      pickplace.F: [auto_release]
