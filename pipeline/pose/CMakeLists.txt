# pipeline/pose: filled in by its module work.
