"""Champion logs: one MCAP file per run (see `layout`), written by `ChampionLogger`, read by `read_log`."""

from mjx_biped.log.layout import LOG_NAME
from mjx_biped.log.reader import GenerationLog, RunLog, read_log
from mjx_biped.log.writer import ChampionLogger

__all__ = ["LOG_NAME", "ChampionLogger", "GenerationLog", "RunLog", "read_log"]
