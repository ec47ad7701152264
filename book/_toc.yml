# Chapters in numerical order; list only files that exist.
format: jb-book
root: intro
chapters:
  - file: 01_introduction
  - file: 02_simulated_world
  - file: 03_bayes_filters
  - file: 03b_gaussian_filters
  - file: 04_fusing_maps
  - file: 05_particle_filters
  - file: 06_joist_network
  - file: 07_fastslam
  - file: 07b_adding_a_sensor
  - file: 08_sensor_failure
  - file: 09_robot_lab
  - file: 10_teachers_guide
  - file: a1_light_turns
  - file: results
  - file: bibliography
