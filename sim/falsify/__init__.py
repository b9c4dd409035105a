"""Falsification campaigns on the bundled autoland, and the root cause of each counterexample.

A campaign (:mod:`.space`, a TOML file or options) names the parameters to search and their
ranges; a method (:mod:`.methods`) proposes runs; each run (:mod:`.evaluate`) flies the
autoland with the online monitor attached and stops early once its verdict is decided; the
record (:mod:`.record`) keeps every run so that a campaign resumes; counterexamples are
trace files that ``specmon sim --replay`` flies again bit for bit; :mod:`.diagnose` tells
whether a counterexample with vision in the loop comes from perception, from the
controller, or from both; :mod:`.figures` and :mod:`.report` draw and write it up.
"""

from .campaign import CampaignResult, run_campaign
from .evaluate import RunRecord, RunRequest, evaluate, replay
from .space import Campaign, campaign_from_dict, load_campaign

__all__ = ["Campaign", "CampaignResult", "RunRecord", "RunRequest", "campaign_from_dict", "evaluate",
           "load_campaign", "replay", "run_campaign"]
