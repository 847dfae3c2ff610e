defaults:
  - robot: paper
  - env: paper
  - task: paper
  - reward: paper
  - randomization: paper
  - _self_

seed: 0
