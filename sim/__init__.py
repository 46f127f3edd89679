"""The simulator: MuJoCo worlds (grip and lift arm, box-pushing robot, finger pointing), their sensors,
the experimenters of chapters 5-7, and the pure simulator core the `sim` process runs."""
