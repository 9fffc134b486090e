# validation module: added by its issue.
