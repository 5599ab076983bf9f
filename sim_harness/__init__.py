"""A loopback MAVLink vehicle that real clients (mavsdk, pymavlink, MAVProxy) accept unchanged."""
