# mav_trajectory_generation segments file (yaml_io.cpp layout), two 2-axis segments.
# yaml-cpp prints doubles like 1e-05, which PyYAML alone would read as text.
segments:
  - N: 3
    D: 2
    time: 1500000000  # [ns]
    coefficients:
      - [1, 0.5, 1e-05]
      - [-2, 0, 0.25]
  - N: 3
    D: 2
    time: 250000000  # [ns]
    coefficients:
      - [2.25, -1, 0]
      - [-1.4375, 0.75, 0]
