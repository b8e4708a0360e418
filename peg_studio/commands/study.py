"""`peg-studio study`: run a study protocol (in the studio, or headless as a pilot) and export it.

`study run STUDY.toml` opens the studio in study mode: the operator screen, then the
participant view. With `--participant ID --input bot:NAME --headless` it runs the whole
protocol without a window: synthetic demonstrators record the trials, synthetic raters
rate. `--resume` carries on a participant whose run stopped (a crash, a power loss).
`study export STUDY.toml --out DIR` writes the dataset to hand in (`peg-studio check DIR`
validates it).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from peg_studio.commands import whole_number
from peg_studio.paths import DEFAULT_SESSIONS_DIR

HELP = "run a study (operator and participant screens, or a headless pilot); export its dataset"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    sub = parser.add_subparsers(dest="study_command", metavar="ACTION", required=True)
    run = sub.add_parser("run", help="run the study for a participant", description=_doc())
    run.add_argument("study", metavar="STUDY", help="study name or .toml file")
    _data_argument(run)
    run.add_argument("--participant", metavar="ID", help="participant id (a pseudonym, e.g. P01)")
    run.add_argument("--condition", metavar="NAME", help="the study's condition for them")
    run.add_argument(
        "--session", type=whole_number(1), default=1, help="their session number (default 1)"
    )
    run.add_argument(
        "--resume", action="store_true", help="carry on a participant who was here before"
    )
    run.add_argument(
        "--input", metavar="SOURCE", help="input for every recording block (a pilot: bot:NAME)"
    )
    run.add_argument(
        "--headless", action="store_true", help="no window: a pilot with synthetic participants"
    )
    export = sub.add_parser("export", help="write the study's dataset to a folder")
    export.add_argument("study", metavar="STUDY", help="study name or .toml file")
    _data_argument(export)
    export.add_argument("--out", metavar="DIR", type=Path, required=True, help="dataset folder")
    survey = sub.add_parser(
        "import-ratings",
        help="a questionnaire tool's CSV export of a rating survey, as a ratings file",
        description=(
            "Read an online survey's answers (one row per respondent; question columns named "
            "BATCH|DEMO|SPEC, BATCH|overall, BATCH|priority) into the ratings file that "
            "peg-studio learn --ratings reads."
        ),
    )
    survey.add_argument("answers", metavar="CSV", type=Path, help="the tool's CSV export")
    survey.add_argument("--out", metavar="FILE", type=Path, required=True, help="ratings CSV")
    survey.add_argument(
        "--rater-column", default="rater", metavar="NAME", help="the respondent id's column"
    )
    survey.add_argument("--attention-column", metavar="NAME", help="the attention check's column")
    survey.add_argument(
        "--attention-answer", type=whole_number(1), metavar="N", help="its right answer (1-5)"
    )


def _doc() -> str:
    return (__doc__ or "").split("\n\n")[1]


def _data_argument(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--data",
        metavar="DIR",
        type=Path,
        help="where the study's data lives (default: SESSIONS/studies/STUDY-ID)",
    )


def data_dir(args: argparse.Namespace, study_id: str) -> Path:
    return args.data or DEFAULT_SESSIONS_DIR / "studies" / study_id


def run(args: argparse.Namespace) -> int:
    from peg_studio.study.protocol import load_study

    if args.study_command == "import-ratings":
        return _import_ratings(args)
    study = load_study(args.study)
    folder = data_dir(args, study.id)
    if args.study_command == "export":
        from peg_studio.study.export import export_study

        dataset = export_study(study, folder, args.out)
        print(
            f"wrote {args.out}: {dataset.trials} trials of {dataset.participants} participant"
            f"{'s' * (dataset.participants != 1)}, {dataset.files} files (check it with "
            f"peg-studio check {args.out})"
        )
        return 0
    if args.headless:
        return _pilot(args, study, folder)
    from peg_studio.ui.study import run_study_studio

    return run_study_studio(args, study, folder)


def _pilot(args: argparse.Namespace, study, folder: Path) -> int:
    from peg_studio.errors import ConfigError
    from peg_studio.study.participant import ParticipantRun
    from peg_studio.study.pilot import run_pilot

    if not args.participant or not args.input:
        raise ConfigError(
            "a headless study run is a pilot: give --participant ID and --input bot:NAME"
        )
    participant = ParticipantRun.begin(
        study,
        folder,
        args.participant,
        condition=args.condition,
        session=args.session,
        resume=args.resume,
    )
    try:
        run_pilot(participant, args.input)
    finally:
        participant.close()
    print(f"{args.participant}: study {study.id} done; log {participant.log.path}")
    return 0


def _import_ratings(args: argparse.Namespace) -> int:
    from peg_studio.errors import ConfigError
    from peg_studio.study.survey_import import SurveyColumns, import_survey_csv, write_ratings

    if (args.attention_column is None) != (args.attention_answer is None):
        raise ConfigError("give --attention-column and --attention-answer together")
    columns = SurveyColumns(args.rater_column, args.attention_column, args.attention_answer)
    specs, rows = import_survey_csv(args.answers, columns)
    write_ratings(args.out, specs, rows)
    raters = {row["rater"] for row in rows}
    print(f"wrote {args.out}: {len(rows)} ratings by {len(raters)} raters of {', '.join(specs)}")
    return 0
