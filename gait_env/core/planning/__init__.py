"""What the MPC is asked to do: footholds (:mod:`.footstep`), the body reference and its trims
(:mod:`.reference`), and the switch candidates scored by MPC cost (:mod:`.candidates`, eq. 16)."""
