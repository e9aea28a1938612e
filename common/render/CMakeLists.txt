# lightbone_render: see the headers
