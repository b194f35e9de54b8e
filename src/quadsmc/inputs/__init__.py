"""What acts on the closed loop from outside: the references it tracks
(`quadsmc.inputs.references`) and the disturbances it rejects
(`quadsmc.inputs.disturbances`), both compiled functions of time and state."""
