# lightbone-descriptor
