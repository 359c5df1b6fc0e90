# The rendered-camera suite: the paper's illumination and background conditions, and one
# mixed disturbance, seen through Drake's RgbdSensor (perception.mode: rendered; ArUco
# markers on the box, detection and PnP on the rendered image: dct_drake/rendering.py,
# dct_drake/marker_detection.py). The light, exposure and clutter change the image itself,
# unlike paper_suite.yaml's illumination/background scenarios, which are noise settings of
# the analytic camera. Each trial renders 30 frames per second of simulated time: run it
# with --plant kinematic and few attempts (see NOTES-rendered.md for the speed).
# Paths are relative to this file.
name: rendered_suite
scenarios:
  - {file: rendered_mixed_disturbance.yaml, category: mixed}
  - {file: rendered_dim_light.yaml, category: illumination}
  - {file: rendered_coloured_light.yaml, category: illumination}
  - {file: rendered_overexposed.yaml, category: illumination}
  - {file: rendered_clutter.yaml, category: background}
