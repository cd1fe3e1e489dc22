# The paper's first case (Sec. VI-A, Eqs. 9-10): x, y, z and heading share the
# nodes [0, 2, 3, 1] at the times [0, 1, 3, 5] s; three segments, rest to rest.
# `quadtraj compare` plans minimum jerk against minimum snap on these nodes.
version: 1
name: paper_nodes_0231
description: "Eqs. 9-10: x = y = z = heading nodes [0, 2, 3, 1], t = [0, 1, 3, 5]"
waypoints:        # columns, as the paper writes them (x, y, z in m, yaw in rad)
  x: [0, 2, 3, 1]
  y: [0, 2, 3, 1]
  z: [0, 2, 3, 1]
  yaw: [0, 2, 3, 1]
times: [0, 1, 3, 5]
order: snap
start: rest
end: rest
