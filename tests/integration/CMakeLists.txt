# integration tests: real binaries on loopback
