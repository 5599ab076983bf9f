"""The companion process: read the vehicle over MAVLink, plan with IESOVG, upload with mavsdk, verify."""
