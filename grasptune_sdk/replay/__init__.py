"""Episode replays: re-simulate a benchmark trial and record what happened (MP4 and Rerun ``.rrd``).

Recording is an observer of the Refiner's ticks (:class:`~grasptune_sdk.replay.recorder.EpisodeRecorder`),
so the replayed episode runs the benchmark's own code path. Video and Rerun output need the ``replay`` extra.
"""
