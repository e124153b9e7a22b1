# sim/cli: filled in by its module work.
