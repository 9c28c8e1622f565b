# Reference SFP hyperparameters (paper Sec. 6); used as defaults by the training configs.
sfp:
  t_pred: 16
  obs_history: 2
  t_chunk: 8
  sigma0: 0.4
  k: 10.0
