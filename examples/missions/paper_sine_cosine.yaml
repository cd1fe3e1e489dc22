# The paper's second case (Sec. VI-A, Eq. 11): sine- and cosine-like nodes,
# four nodes at t = [0, 1.5, 4.5, 6] s, rest to rest, no heading.
version: 1
name: paper_sine_cosine
description: "Eq. 11: x = [0, 2, 0, -2], y = [0, 1, 0, -1], z = [1, 0, -1, 0], t = [0, 1.5, 4.5, 6]"
waypoints:
  x: [0, 2, 0, -2]
  y: [0, 1, 0, -1]
  z: [1, 0, -1, 0]
times: [0, 1.5, 4.5, 6]
order: snap
start: rest
end: rest
