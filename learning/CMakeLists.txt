# learning module: added by its issue.
