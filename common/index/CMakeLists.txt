# lightbone_index: see the headers
