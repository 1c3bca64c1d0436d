# firmware: filled in by its issue.
