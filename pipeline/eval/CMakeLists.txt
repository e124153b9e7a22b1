# pipeline/eval: filled in by its module work.
