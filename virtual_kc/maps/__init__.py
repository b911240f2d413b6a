"""K&C maps of a model on a grid of wheel and rack travel, and an FMI 2.0 FMU built from them
(docs/fmu.md): :mod:`.maps` tabulates, :mod:`.fmu` writes the FMU."""
