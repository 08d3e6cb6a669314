"""Plug-ins a user writes outside the package: a search policy and a relevancy backend.

Run them with the repository root as the current directory (docs/plugins.md):

    hideseek eval closed-loop --layouts 100 --objects keys --train-days 1 --workers 2 \\
        --policies examples.nearest_likely:NearestLikely,bayes \\
        --relevancy examples.blurred_groundtruth:BlurredGroundTruth --run-dir runs/plugins
"""
