# sim/scene: filled in by its module work.
