"""rotorcosim subsystem models: physics (plain numpy) plus one thin FMU slave per subsystem."""
