"""`parkour` command line. Every sub-app module imports only typer at top level: heavy imports happen inside commands
so `parkour --help` stays well under a second."""

import typer

from orchestrator.cli import bench, bench_sim, eval_cmds, pipeline, registry_cmds, sim_cmds, stage_cmds, terrain_cmds
from orchestrator.cli import store_cmds

app = typer.Typer(help="Train, distil, fine-tune and evaluate parkour policies as versioned experiments.",
                  no_args_is_help=True, pretty_exceptions_enable=False)
app.add_typer(pipeline.app, name="pipeline", help="Run, plan and inspect pipeline DAGs.")
store_cmds.register(registry_cmds.app)  # registry gc
app.add_typer(registry_cmds.app, name="registry", help="Browse, promote and export registered artifacts.")
app.add_typer(terrain_cmds.app, name="terrain", help="List and render terrains.")
app.add_typer(sim_cmds.app, name="sim", help="Simulation utilities (depth demo).")
app.add_typer(stage_cmds.app, name="stage", help="Run one stage standalone.")
bench_sim.register(bench.app)  # bench env
app.add_typer(bench.app, name="bench", help="Benchmarks printing JSON.")
pipeline.register_top_level(app)  # add-terrain
stage_cmds.register_top_level(app)  # evaluate, report
eval_cmds.register_top_level(app)  # evaluate REF..., report PIPELINE
