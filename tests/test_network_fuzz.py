"""About 2,000 fuzz payloads per subscribed key against a live robot and workstation (``bench/fuzz.py``).

Random bytes, truncated valid messages, CDR with extreme values (NaN, ±inf, ±max, subnormals) and huge
lengths on every key the two processes subscribe to. Both must stay up and keep publishing status, log no
traceback, keep the base within its limits (it is driven flat out once, so the check sees a peak), and
count every payload their decoder refuses — each random and truncated one among them.
"""

from __future__ import annotations

import pytest

from bench.fuzz import run_checked
from common import keys

IMAGES = (keys.COLOR, keys.DEPTH)  # a consumer may refuse a decoded image too (counted when it sees it)


@pytest.mark.slow
def test_fuzzing_every_subscribed_key_crashes_nothing_and_every_bad_payload_is_counted() -> None:
    result = run_checked(2000)
    print(result.report())
    assert result.problems(rss=False) == []
    assert {k.topic for k in result.keys} >= {keys.CMD_VEL, keys.ESTOP, keys.RESUME, keys.ODOM, keys.TARGET,
                                               keys.SELECT, *IMAGES}
    for k in result.keys:
        assert k.bad["random"] == k.sent["random"] == 400 and k.bad["truncated"] == k.sent["truncated"] == 400
        if k.topic in IMAGES:
            assert k.expected <= k.counted <= sum(k.sent.values()), k
        else:
            assert k.counted == k.expected, k
