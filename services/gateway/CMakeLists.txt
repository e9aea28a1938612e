# lightbone-gateway
