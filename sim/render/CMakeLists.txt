# sim/render: filled in by its module work.
