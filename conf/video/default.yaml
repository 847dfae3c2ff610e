# Videos of landings: evaluate's `video=true` (short for video.enabled=true) renders the first
# `episodes` evaluation episodes to MP4; training logs one every eval.video_every evaluations.
enabled: false
episodes: 1                # the first K evaluation episodes (episode i: stream i of eval)
width: 640                 # px, the picture of one policy (even: H.264 needs even sizes)
height: 360                # px (even); the strip of numbers goes under it
strip_height: 120          # px (even)
fps: 50                    # frames per second of the file; real time shows one frame every
                           # 1/fps s of simulated time (at 50 fps: every control step)
slow_motion: false         # true: around the first touchdown, one frame per physics substep
slow_window: [0.1, 0.5]    # s before and after the first touchdown shown in slow motion
shadow_size: 1024          # px of the shadow map; 0: no shadows (about 2x faster on Mesa)
multisamples: 0            # anti-aliasing samples per pixel; 4 smooths edges at ~2x the cost
camera:                    # beside the slope, looking along its contour line, following the body
  distance: 4.5            # m
  elevation: -12.0         # deg, negative looks down
grid:                      # lines on the slope plane, so that its tilt is visible
  spacing: 0.5             # m
  half_size: 6.0           # m
gif:                       # the README GIF (experiments/make_media.py): small, short, real time
  width: 400               # px of one policy's picture (its height and strip scale with it)
  fps: 25
  seconds: 3.0             # of simulated time from the episode start
