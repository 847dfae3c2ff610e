"""Seeing a landing: offscreen rendering of recorded episodes to MP4/GIF (conf/video), with a
strip of the task's numbers under the picture, and the OpenGL backend choice it needs.

gl.py picks a working OpenGL backend; scene.py renders a recording's physics states from a
camera beside the slope; strip.py draws the numbers; clip.py turns recordings into frames and
files; training.py makes the periodic evaluation's videos. lunar_exp.view is the interactive
counterpart (a display is needed)."""
