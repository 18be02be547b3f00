"""Pipelines of stages: schema and loading (`loader.load_pipeline`), content keys (`keys`), the plan
(`plan.plan`), the driver (`engine.Engine`), executors (local processes or Ray), status, `add-terrain` extension
(`extend`) and the `parkour` CLI (`cli`). The driver is the only process that writes the registry."""
