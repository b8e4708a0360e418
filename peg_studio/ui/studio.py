"""Starting the studio from the command line, in a window or headless."""

from __future__ import annotations

import argparse
import os

from peg_studio.errors import ConfigError, DeviceError, PegError

HEADLESS_TAIL_FRAMES = 2


INVISIBLE_VIDEO_DRIVERS = frozenset({"offscreen", "dummy"})


def run_studio(args: argparse.Namespace) -> int:
    """Open Home on the chosen task; headless runs play a script and may save a screenshot."""
    if args.headless:
        os.environ["SDL_VIDEODRIVER"] = "dummy"
        os.environ.setdefault("SDL_AUDIODRIVER", "dummy")
    import pygame

    from peg_studio.tasks import DEFAULT_TASK, load_task
    from peg_studio.ui.app import App, StudioContext
    from peg_studio.ui.failures import describe_failure, setup_logging
    from peg_studio.ui.headless import load_script
    from peg_studio.ui.home import HomeScene

    task = load_task(args.task or DEFAULT_TASK)
    if args.replay is not None and not args.input.startswith("can:"):
        raise ConfigError(
            f"--replay LOG plays a CAN log: it needs --input can:FILE, not {args.input!r}"
        )
    steps = load_script(args.script) if args.script is not None else []
    context = StudioContext(
        task_name=task.name,
        sessions_dir=args.sessions,
        input_spec=args.input,
        can_replay=args.replay,
        operator=args.operator,
        seed=args.seed,
        window_size=args.size,  # (width, height), checked by the --size type
        log_path=setup_logging(),
    )
    try:
        app = App(context, HomeScene(), headless=args.headless)
    except pygame.error as error:
        raise DeviceError(
            f"cannot open the studio's window ({error}); run it in a desktop session, "
            "or headless with --headless"
        ) from None
    driver = pygame.display.get_driver()
    if not args.headless and driver in INVISIBLE_VIDEO_DRIVERS:
        app.close()  # SDL fell back to drawing nowhere: nobody would see the window
        raise DeviceError(
            f"no display found (SDL chose its '{driver}' video driver); run the studio in a "
            "desktop session (DISPLAY or WAYLAND_DISPLAY set), or headless with --headless"
        )
    try:
        _play(app, steps, args)
    except PegError:
        raise
    except Exception as error:  # the loop guards scenes; this is the loop itself failing
        failure = describe_failure(error, "running the studio")
        raise PegError(" ".join(failure.lines())) from None
    finally:
        app.close()
    return 0


def _play(app, steps, args: argparse.Namespace) -> None:
    """Run the loop: a headless run stops after `--frames`, or once its script has played."""
    from peg_studio.ui.headless import ScriptPlayer

    frames = args.frames
    if steps:
        player = ScriptPlayer(steps)
        app.frame_before.append(player)
        if frames is None and args.headless:
            while len(app.stack) and not player.finished:
                app.frame(1.0 / app.fps)
            frames = HEADLESS_TAIL_FRAMES
    elif frames is None and args.headless:
        frames = HEADLESS_TAIL_FRAMES
    app.run(frames)
    if args.screenshot is not None and len(app.stack):
        app.draw(0.0)
        app.screenshot(args.screenshot)
