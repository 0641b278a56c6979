# usan/Hallway-v0: a person walks towards the robot in a corridor 2-3 m wide.
# Social test: keep to the right, keep out of personal space.
name: hallway
description: A corridor 2-3 m wide; a person walks towards the robot.
layout:
  kind: hallway
  length: [12.0, 16.0]
  width: [2.0, 3.0]
  walkers: 1
  walker_start: [6.0, 9.0]
  walker_lateral: [-0.3, 0.3]
  doors: [1, 3]
task:
  max_episode_steps: 300
