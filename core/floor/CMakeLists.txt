# module floor
