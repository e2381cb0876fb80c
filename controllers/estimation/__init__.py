"""State estimators on the sensors: the Kalman filter of the linear designs, the EKF of the MPC."""
