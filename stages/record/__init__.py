"""The `record` stage: expert roll-outs in the student's env, kept as a dataset artifact for behaviour cloning."""
