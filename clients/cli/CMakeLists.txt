# lightbone CLI
