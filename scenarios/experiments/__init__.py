"""Experiments on the truck: scenario files, comparisons, equal effort, the
decomposition ideal → realistic, the paper's findings, work–precision."""
