# sdk: filled in by its issue.
