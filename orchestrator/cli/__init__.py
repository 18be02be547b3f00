"""`parkour` command line. Every sub-app module imports only typer at top level: heavy imports happen inside commands
so `parkour --help` stays well under a second."""

import os

import typer

# torch's OpenMP threads spin while they wait for work: on a machine busier than its cores (stages side by side,
# other jobs) a 2-thread PPO update ran 5-9x slower than on 1 thread, with sleeping waiters 2.1-2.6x faster.
# Read once, when torch loads (in a command, or a stage's worker that
# inherits it); a user's own setting wins.
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

from orchestrator.cli import bench, bench_sim, eval_cmds, pipeline, registry_cmds, sim_cmds, stage_cmds, terrain_cmds
from orchestrator.cli import compare_cmds, store_cmds

app = store_cmds.OneLineErrors(help="Train, distil, fine-tune and evaluate parkour policies as versioned experiments.",
                               no_args_is_help=True, pretty_exceptions_enable=False)


def _show_version(value: bool) -> None:
    if value:
        from importlib.metadata import version

        typer.echo(f"parkour {version('parkour')}")
        raise typer.Exit()


@app.callback()
def _root(show_version: bool = typer.Option(False, "--version", callback=_show_version, is_eager=True,
                                            help="Print the version and exit.")) -> None:
    pass


def _flags_without_a_value_type() -> None:
    """typer's rich help prints `<bool>` after an on/off flag as if it took a value (its plain help does not)."""
    from typer.core import TyperOption

    shown = getattr(TyperOption, "display_type_rich", None)
    if shown is None:
        return

    def display_type_rich(self, ctx):
        return None if self.is_flag and self.metavar is None else shown(self, ctx)

    TyperOption.display_type_rich = display_type_rich


_flags_without_a_value_type()
app.add_typer(pipeline.app, name="pipeline", help="Run, plan and inspect pipeline DAGs.")
store_cmds.register(registry_cmds.app)  # registry gc, rebuild-index
app.add_typer(registry_cmds.app, name="registry", help="Browse, promote and export registered artifacts.")
app.add_typer(terrain_cmds.app, name="terrain", help="List and render terrains.")
app.add_typer(sim_cmds.app, name="sim", help="Simulation utilities (depth demo).")
app.add_typer(stage_cmds.app, name="stage", help="Run one stage standalone.")
bench_sim.register(bench.app)  # bench env
app.add_typer(bench.app, name="bench", help="Benchmarks printing JSON.")
pipeline.register_top_level(app)  # add-terrain
stage_cmds.register_top_level(app)  # evaluate, report
eval_cmds.register_top_level(app)  # evaluate REF..., report PIPELINE
compare_cmds.register_top_level(app)  # compare A B
