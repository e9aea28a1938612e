# lightbone_lfd: see the headers
