"""The MuJoCo side: the robot model and its state (:mod:`.robot`), the headless OpenGL backend
chosen before MuJoCo loads (:mod:`.headless_gl`), annotated video frames (:mod:`.video_frames`),
and the actuators' electrical model (:mod:`.motors`: currents and Joule losses from the torques).

Imports nothing here, so that ``import gait_env`` can choose the GL backend before MuJoCo loads.
"""
