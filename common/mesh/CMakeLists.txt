# lightbone_mesh: see the headers
