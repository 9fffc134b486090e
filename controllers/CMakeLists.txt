# controllers module: added by its issue.
