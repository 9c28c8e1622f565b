"""The paper's reference horizons, in one place: every config defaults to these."""

T_PRED = 16  # demo steps one trajectory xi(t), t in [0, 1], spans (the prediction horizon)
T_CHUNK = 8  # steps streamed open-loop from one observation (t in [0, T_CHUNK / T_PRED])
OBS_HORIZON = 2  # observations in the history h the velocity field is conditioned on
