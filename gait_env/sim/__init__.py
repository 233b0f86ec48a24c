"""The MuJoCo side: the robot model and its state (:mod:`.robot`), the headless OpenGL backend
chosen before MuJoCo loads (:mod:`.headless_gl`), and annotated video frames (:mod:`.video_frames`).

Imports nothing here, so that ``import gait_env`` can choose the GL backend before MuJoCo loads.
"""
