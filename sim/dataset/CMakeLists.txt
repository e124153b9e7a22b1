# sim/dataset: filled in by its module work.
