"""`ppmc-verify cache clear | path`: the results cache of the report's stages (:mod:`ppmc_verify.pipeline.cache`)."""

from __future__ import annotations

import typer

from ._app import EXIT_OK, JSON_OPT, app, console, edge, print_json

cache_app = typer.Typer(help="The results cache (stage results of earlier runs, JSON under the user's cache directory).",
                        no_args_is_help=True)
app.add_typer(cache_app, name="cache")


@cache_app.command("clear")
@edge
def clear(json_output: bool = JSON_OPT) -> None:
    """Remove every cached stage result."""
    from ppmc_verify.pipeline.cache import cache_dir, clear as clear_dir

    d = cache_dir()
    n = clear_dir(d)
    if json_output:
        print_json({"verdict": "done", "removed": n, "directory": str(d)})
    else:
        console.print(f"removed {n} cache entr{'y' if n == 1 else 'ies'} from {d}", markup=False)
    raise typer.Exit(EXIT_OK)


@cache_app.command("path")
@edge
def path(json_output: bool = JSON_OPT) -> None:
    """Print the cache directory (PPMC_VERIFY_CACHE_DIR, else the user's cache directory)."""
    from ppmc_verify.pipeline.cache import cache_dir

    if json_output:
        print_json({"verdict": "done", "directory": str(cache_dir())})
    else:
        console.print(str(cache_dir()), markup=False)
    raise typer.Exit(EXIT_OK)
