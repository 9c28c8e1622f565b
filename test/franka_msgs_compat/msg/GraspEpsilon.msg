float64 inner 0.005 # [m]
float64 outer 0.005 # [m]
