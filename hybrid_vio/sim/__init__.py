"""Ground-truth underwater simulator (docs/simulator.md): scene configs -> ASL sequences with
exact trajectory, IMU, pressure, images, depth and animals. Entry point: simulate.simulate."""
