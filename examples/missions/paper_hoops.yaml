# The paper's two-hoop course (Sec. VI-B, Eq. 12): the nodes it picked by hand,
# minimum snap, t0 = 0 s and tf = 6 s, every segment between 1 and 3 s, K_tau = 1.
# The paper reports the node times [0, 1.9557, 3.0000, 5.9999] from fmincon.
# It gives neither the hoops' radius nor their orientation: 0.5 m, and normals along
# the paper's trajectory's direction of travel at the hoop centres (as in
# quadtraj.experiments.hoop_course.HOOP_NORMALS), are our choice, as is the
# vehicle radius of 0.1 m that every hoop margin subtracts (as in the report).
version: 1
name: paper_hoops
description: "Sec. VI-B: minimum snap through two hoops with time allocation (K_tau = 1)"
waypoints:
  x: [0.0426, 1.3905, 1.7822, 3.4758]
  y: [-0.0743, 1.2813, 2.3309, 3.4679]
  z: [-0.5, 0.25, 0.75, 0.0]
order: snap
start: rest
end: rest
timing:
  mode: optimize
  t0: 0.0
  tf: 6.0
  bounds: [1.0, 3.0]   # s, per segment
  k_tau: 1.0
hoops:
  - {name: hoop1, center: [1.0, 1.0, 0.0], normal: [0.604, 0.690, 0.399], radius: 0.5}
  - {name: hoop2, center: [3.0, 3.0, 0.5], normal: [0.843, 0.390, -0.371], radius: 0.5}
vehicle:
  preset: paper
  radius: 0.1          # m, bounding sphere; hoop margins subtract it
controller:
  type: pd
  gains:               # Eq. 13
    kd_position: [0.5, 0.5, 0.5]
    kp_position: [4.5, 4.5, 4.5]
    kd_attitude: [0.5, 0.5, 0.5]
    kp_attitude: [75.0, 100.0, 20.0]
simulation:
  outside: hold
