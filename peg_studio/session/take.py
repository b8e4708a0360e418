"""One take (one recording) from start to saved or discarded: the state machine of recording.

The studio's Record scene and ``peg-studio record`` both record through a
`Take`, so pausing, a lost input device, the end of the episode and stopping
mean the same in both and write the same session file. A `Take` drives one
`SessionRecorder`; it lives in the session layer because it needs nothing
above it (no input device, no drawing), so it is tested on its own::

    READY        --start-->        RECORDING (DEVICE_LOST while the device is gone)
    RECORDING    --step-->         RECORDING, or EPISODE_OVER once the env ends the episode
    RECORDING    --pause-->        PAUSED
    RECORDING    --device_lost-->  DEVICE_LOST
    DEVICE_LOST  --device_back-->  RECORDING
    DEVICE_LOST  --pause-->        PAUSED (the device's return does not resume it)
    PAUSED       --resume-->       RECORDING (DEVICE_LOST while the device is gone)
    RECORDING, PAUSED, DEVICE_LOST, EPISODE_OVER  --stop-->     SAVED
    RECORDING, PAUSED, DEVICE_LOST, EPISODE_OVER  --discard-->  DISCARDED

`toggle_pause()` is pause() or resume(), as a pause button means. Any other
call raises `TakeError` naming the state and what to do instead, except the
device notices: `device_lost()` and `device_back()` are accepted in every
state (a device comes and goes when it likes) and only remembered where the
table has no row for them. The file is paused for exactly as long as the take
is PAUSED or DEVICE_LOST, so no step is recorded twice or lost; a take stopped
while paused ends with that pause open.
"""

from __future__ import annotations

import enum
import os
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

from peg_studio.errors import TakeError
from peg_studio.session.model import Session
from peg_studio.session.writer import SessionRecorder

if TYPE_CHECKING:
    import gymnasium

    from peg_studio.tasks import Task

__all__ = ["Take", "TakeState"]


class TakeState(enum.Enum):
    READY = "ready"
    """Not started: no file yet."""
    RECORDING = "recording"
    PAUSED = "paused"
    """Paused by the person; only resume() records again."""
    DEVICE_LOST = "device_lost"
    """Paused because the input device went away; it records again when the device is back."""
    EPISODE_OVER = "episode_over"
    """The env ended the episode (goal, hard failure, time limit): stop() saves the take."""
    SAVED = "saved"
    DISCARDED = "discarded"


_ACTIVE = frozenset({TakeState.RECORDING, TakeState.PAUSED, TakeState.DEVICE_LOST})
_ENDABLE = _ACTIVE | {TakeState.EPISODE_OVER}

_INSTEAD = {
    TakeState.READY: "start() it first",
    TakeState.RECORDING: "it records already",
    TakeState.PAUSED: "resume() it first",
    TakeState.DEVICE_LOST: "plug the input device back in, or stop or discard the take",
    TakeState.EPISODE_OVER: "its episode ended: stop() saves it",
    TakeState.SAVED: "it is over: start a new take",
    TakeState.DISCARDED: "it is over: start a new take",
}


class Take:
    """One recording of one episode of `env` into a new session file in `folder`.

    `start` resets the env with `seed` and creates the file; the outcome when it
    is stopped is derived from the recording (see `SessionRecorder`). `session`
    is the recorded `Session` once the take is saved or discarded.
    """

    def __init__(
        self,
        folder: str | os.PathLike[str],
        *,
        task: Task,
        env: gymnasium.Env,
        seed: int | None,
        operator: str,
        input_device: str,
        raw_log_suffix: str | None = None,
    ) -> None:
        self.folder = Path(folder)
        self.raw_log_suffix = raw_log_suffix
        """The input keeps its raw traffic beside the session in a file of this type."""
        self.task = task
        self.env = env
        self.seed = seed
        self.operator = operator
        self.input_device = input_device
        self.state = TakeState.READY
        self.device_present = True
        self.session: Session | None = None
        self._recorder: SessionRecorder | None = None

    # --- what the take has recorded -----------------------------------------------------------

    @property
    def active(self) -> bool:
        """Recording, paused or waiting for its device: it can be paused, stopped, discarded."""
        return self.state in _ACTIVE

    @property
    def endable(self) -> bool:
        """Active, or its episode is over: it can be stopped or discarded."""
        return self.state in _ENDABLE

    @property
    def steps(self) -> int:
        return self._recorder.steps if self._recorder is not None else 0

    @property
    def path(self) -> Path:
        """The session file."""
        return self._started("name the file of").path

    @property
    def raw_log_path(self) -> Path | None:
        """The input's raw log beside the session file, as its header names it (or None)."""
        return self._started("name the raw log of").writer.raw_log_path

    @property
    def observation(self) -> Any:
        """The env's observation after the last step (or the reset)."""
        return self._started("read the observation of").last_observation

    @property
    def info(self) -> Mapping[str, Any]:
        """The env's info after the last step (or the reset): its signals, params at reset."""
        return self._started("read the info of").last_info

    # --- transitions --------------------------------------------------------------------------

    def start(self) -> None:
        """Reset the env with the seed and create the session file (synced to disk)."""
        self._require("start", TakeState.READY)
        self._recorder = SessionRecorder.create(
            self.folder,
            task=self.task,
            env=self.env,
            seed=self.seed,
            operator=self.operator,
            input_device=self.input_device,
            raw_log_suffix=self.raw_log_suffix,
        )
        self.state = TakeState.RECORDING
        if not self.device_present:
            self._recorder.pause()
            self.state = TakeState.DEVICE_LOST

    def step(
        self, action: Any, raw: Mapping[str, Any] | None = None
    ) -> tuple[Any, Any, bool, bool, dict[str, Any]]:
        """Step the env with `action` and record it with the device's `raw` values."""
        self._require("step", TakeState.RECORDING)
        recorder = self._started("step")
        result = recorder.step(action, raw=raw)
        if recorder.episode_over:
            self.state = TakeState.EPISODE_OVER
        return result

    def pause(self) -> None:
        self._require("pause", TakeState.RECORDING, TakeState.DEVICE_LOST)
        self._started("pause").pause()  # already paused in the file when the device is lost
        self.state = TakeState.PAUSED

    def resume(self) -> None:
        self._require("resume", TakeState.PAUSED)
        if self.device_present:
            self._started("resume").resume()
            self.state = TakeState.RECORDING
        else:
            self.state = TakeState.DEVICE_LOST

    def toggle_pause(self) -> None:
        """What a pause button does: resume a paused take, else pause it."""
        if self.state is TakeState.PAUSED:
            self.resume()
        else:
            self.pause()

    def device_lost(self) -> None:
        """The input device went away: a recording take waits for it, paused."""
        self.device_present = False
        if self.state is TakeState.RECORDING:
            self._started("pause").pause()
            self.state = TakeState.DEVICE_LOST

    def device_back(self) -> None:
        """The input device is back: a take that waited for it records again."""
        self.device_present = True
        if self.state is TakeState.DEVICE_LOST:
            self._started("resume").resume()
            self.state = TakeState.RECORDING

    def stop(self) -> Session:
        """Save the take: footer (outcome derived from the recording), sync, close, cache.

        The take is over even when closing the file fails; the error says why, and
        the file is then finished like a crashed recording's (`peg-studio check`).
        """
        self._require("stop", *_ENDABLE)
        recorder = self._started("stop")
        self.state = TakeState.SAVED
        self.session = recorder.close()
        return self.session

    def discard(self) -> Session:
        """End the take marked "discarded": the file stays, scoring and learning skip it."""
        self._require("discard", *_ENDABLE)
        recorder = self._started("discard")
        self.state = TakeState.DISCARDED
        self.session = recorder.discard()
        return self.session

    def _require(self, doing: str, *states: TakeState) -> None:
        if self.state not in states:
            state = self.state.value.replace("_", " ")
            raise TakeError(f"cannot {doing} a take that is {state}: {_INSTEAD[self.state]}")

    def _started(self, doing: str) -> SessionRecorder:
        if self._recorder is None:
            raise TakeError(f"cannot {doing} a take that has not started: start() it first")
        return self._recorder
