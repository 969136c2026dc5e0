"""The seed study (issue 11): its experiments, their champions' evaluations, the published table."""
