"""Every command answers --help, and the groups list their stages."""

import pytest

from transgrasp.cli import build_parser, main

COMMANDS = ["bench", "calibrate", "demo", "grasp", "labware", "plan", "show", "slosh", "synth", "trials"]
STAGES = {"eval": ["det", "depth", "grasp"], "train": ["det", "depth"]}


def test_top_level_lists_every_command(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["--help"])
    assert exc.value.code == 0
    out = capsys.readouterr().out
    for name in [*COMMANDS, *STAGES]:
        assert name in out


@pytest.mark.parametrize(
    "argv", [[c, "--help"] for c in COMMANDS] + [[g, s, "--help"] for g, ss in STAGES.items() for s in ss]
)
def test_each_command_has_help(argv, capsys):
    with pytest.raises(SystemExit) as exc:
        build_parser().parse_args(argv)
    assert exc.value.code == 0
    assert "usage: transgrasp" in capsys.readouterr().out


def test_group_without_stage_prints_help_and_fails(capsys):
    assert main(["eval"]) == 2
    assert "STAGE" in capsys.readouterr().out
    assert main([]) == 2
