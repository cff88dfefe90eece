# module calib
