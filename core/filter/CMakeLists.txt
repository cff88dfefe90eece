# module filter
