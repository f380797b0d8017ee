"""navlab's web front end (viser): the page, its panels and the paced session loop.

``app`` imports ``core``; ``core`` never imports ``app`` or viser.
"""
