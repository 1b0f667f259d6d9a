"""Adaptive ball-trajectory prediction (Zhang, Xiong, Zhao, Chu).

Pure numpy / scipy / filterpy / torch: this package never imports the simulator, so it runs on a real robot
fed by any vision system that gives timestamped 3-D ball positions in the world frame (origin at the centre of
the table surface, z up, x towards the robot; metres, seconds).
"""
