# module map
