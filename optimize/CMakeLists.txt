# optimize module: added by its issue.
