"""Seeded receive-path impairments (ringleader.transport.impair)."""

import json
import math
import random

import pytest

from ringleader.transport import impair
from ringleader.transport.impair import (
    BurstSpec,
    ImpairmentConfig,
    LinkSpec,
    Partition,
    ReceivePath,
    parse_duration,
    parse_probability,
)

PERIOD = 0.02  # 50 Hz


def run(path, sender, n, period=PERIOD, t0=0.0, drain=True):
    """Offer n numbered messages from sender, one per period; drain at each offer time and at the
    end (far in the future). Returns [(deliver_time, sender, payload)]."""
    out = []
    t = t0
    for k in range(n):
        t = t0 + k * period
        path.offer(sender, k, t)
        if drain:
            out += [(t, s, p) for s, p in path.ready(t)]
    end = t + 1e6
    out += [(end, s, p) for s, p in path.ready(end)]
    return out


def binomial_ok(k, n, p, z=5.0):
    mu = n * p
    sd = math.sqrt(n * p * (1 - p))
    return abs(k - mu) <= z * sd


# -- parsing -----------------------------------------------------------------------------------

@pytest.mark.parametrize("text,value", [
    ("50ms", 0.05), ("10 ms", 0.01), ("1s", 1.0), ("250us", 250e-6), ("250µs", 250e-6),
    ("0.02s", 0.02), ("  3 s ", 3.0), ("100ns", 1e-7), ("1e-3s", 1e-3), ("2.5e1ms", 0.025),
    (".5s", 0.5), ("0s", 0.0), ("+2ms", 0.002), (0.25, 0.25), (2, 2.0), (0, 0.0),
])
def test_parse_duration(text, value):
    assert parse_duration(text) == pytest.approx(value, rel=1e-12, abs=0)


@pytest.mark.parametrize("bad,reason", [
    ("", "not a duration: ''"), ("ms", "not a duration: 'ms'"),
    ("-5ms", "a duration must be >= 0, got '-5ms'"), ("5 m", "not a duration: '5 m'"),
    ("5min", "not a duration: '5min'"), ("1,5s", "not a duration"), ("nan", "not a duration"),
    ("inf", "not a duration"), ("5 ms s", "not a duration"), ("1e999s", "'1e999s' is too large"),
    (True, "got bool"), (None, "got NoneType"), ([1], "got list"),
    (-1.0, "a duration must be >= 0, got -1.0"), (math.nan, "must be finite, got nan"),
    (math.inf, "must be finite, got inf"),
    # a string without a unit is refused everywhere (files, flags, control messages)
    ("0.02", "duration '0.02' has no unit (write \"0.02ms\" or \"0.02s\""),
    ("50", "duration '50' has no unit"), (" 1e-3 ", "duration ' 1e-3 ' has no unit"),
])
def test_parse_duration_errors(bad, reason):
    with pytest.raises(ValueError) as e:
        parse_duration(bad)
    assert reason in str(e.value)


def test_a_signed_duration_takes_a_sign_and_still_needs_a_unit():
    assert parse_duration("-20ms", signed=True) == pytest.approx(-0.02, rel=1e-15)
    assert parse_duration(-0.5, signed=True) == -0.5
    with pytest.raises(ValueError, match="has no unit"):
        parse_duration("-20", signed=True)


def test_parse_probability():
    assert parse_probability(0.25) == 0.25
    assert parse_probability(1) == 1.0
    assert parse_probability("0.1") == 0.1
    assert parse_probability(" 5% ") == pytest.approx(0.05)
    for bad in (-0.01, 1.01, "110%", "x", "", True, None, math.nan):
        with pytest.raises(ValueError, match="probability"):
            parse_probability(bad)


def test_specs_validate_and_parse_strings():
    s = LinkSpec(loss="10%", latency="20ms", jitter="5 ms", burst={"p_enter": 0.1, "p_exit": 0.5})
    assert s.loss == pytest.approx(0.1) and s.latency == 0.02 and s.jitter == 0.005
    assert s.burst == BurstSpec(0.1, 0.5, 1.0, 0.0)
    with pytest.raises(ValueError):
        LinkSpec(loss=2)
    with pytest.raises(ValueError):
        LinkSpec(latency="-1ms")
    with pytest.raises(ValueError):
        BurstSpec(p_enter=0.1, p_exit=1.5)
    with pytest.raises(ValueError):
        ImpairmentConfig(seed=-1)
    assert LinkSpec().is_zero and not LinkSpec(reorder=0.1).is_zero


def test_config_from_dict_merges_link_overrides_over_default_and_round_trips():
    spec = {"default": {"loss": 0.1, "latency": "20ms"},
            "links": {"1->2": {"loss": 0.5}, "3->1": {"burst": {"p_enter": 0.01, "p_exit": 0.2}}},
            "skew": {"3": "15ms", "4": -0.01, "5": "-2ms"}, "seed": 7}
    c = ImpairmentConfig.from_dict(spec)
    assert c.link(1, 2) == LinkSpec(loss=0.5, latency=0.02)
    assert c.link(3, 1).burst.p_exit == 0.2 and c.link(3, 1).loss == 0.1
    assert c.link(2, 1) == c.default == LinkSpec(loss=0.1, latency=0.02)
    assert c.skew == {3: 0.015, 4: -0.01, 5: -0.002} and c.seed == 7
    assert c.skewed_time(3, 1.0) == pytest.approx(1.015)
    assert impair.skewed_time(c, 4, 1.0) == pytest.approx(0.99)
    assert impair.skewed_time(c, 9, 1.0) == 1.0 and impair.skewed_time(None, 3, 1.0) == 1.0
    d = c.to_dict()
    json.dumps(d)
    assert ImpairmentConfig.from_dict(d) == c


@pytest.mark.parametrize("bad", [
    {"defualt": {}}, {"default": {"los": 0.1}}, {"links": {"1-2": {}}}, {"links": {"a->b": {}}},
    {"links": {"0->1": {}}}, {"seed": "x"}, {"default": {"burst": {"p_enter": 0.1}}}, [],
    {"links": []}, {"skew": {"x": 1}}, {"skew": {"1": math.inf}},
])
def test_config_from_dict_errors(bad):
    with pytest.raises(ValueError):
        ImpairmentConfig.from_dict(bad)


# -- pass-through ------------------------------------------------------------------------------

class NoDraws:
    def __getattr__(self, name):
        raise AssertionError(f"random stream used: {name}")


def test_zero_spec_is_pass_through_with_no_rng_calls():
    p = ReceivePath(1, ImpairmentConfig(seed=5))
    p.offer(2, b"a", 0.0)
    p.offer(3, b"b", 0.0)
    for link in p._links.values():
        link.rng = NoDraws()
    p.offer(2, b"c", 0.001)
    assert p.pending == 3 and p.next_due() == -math.inf
    assert p.ready(0.001) == [(2, b"a"), (3, b"b"), (2, b"c")]
    assert p.ready(5.0) == []
    for k in range(100):
        p.offer(2, k, 2.0)
    assert p.ready(2.0) == [(2, k) for k in range(100)]
    assert p.stats()["2->1"] == {"offered": 102, "dropped_loss": 0, "dropped_burst": 0,
                                 "dropped_partition": 0, "dropped_queue": 0, "duplicated": 0,
                                 "delayed": 0,
                                 "delivered": 102}


def test_pass_through_delivers_at_offer_time_even_if_ready_is_called_earlier():
    p = ReceivePath(1)
    p.offer(2, "m", 5.0)
    assert p.ready(5.0) == [(2, "m")]


def test_zero_link_among_impaired_links_still_delivers_at_now_in_time_order():
    c = ImpairmentConfig(links={(3, 1): LinkSpec(latency=0.01)})
    p = ReceivePath(1, c)
    p.offer(3, "late", 0.0)      # due 0.01
    p.offer(2, "now", 0.005)     # zero link: due 0.005
    assert p.ready(0.005) == [(2, "now")]
    assert p.ready(0.02) == [(3, "late")]


# -- loss --------------------------------------------------------------------------------------

def test_bernoulli_loss_rate_within_binomial_bounds():
    n, loss = 20000, 0.2
    p = ReceivePath(1, ImpairmentConfig(default=LinkSpec(loss=loss), seed=11))
    got = run(p, 2, n)
    c = p.stats()["2->1"]
    assert c["offered"] == n and c["dropped_loss"] + c["delivered"] == n
    assert len(got) == c["delivered"]
    assert binomial_ok(c["dropped_loss"], n, loss)


def test_loss_deterministic_for_a_seed_and_independent_between_links():
    def kept(seed, sender, receiver, n=4000):
        p = ReceivePath(receiver, ImpairmentConfig(default=LinkSpec(loss=0.5), seed=seed))
        return [m for _, _, m in run(p, sender, n)]

    a = kept(1, 2, 1)
    assert a == kept(1, 2, 1)                 # same seed, same link: same drops
    b = kept(1, 3, 1)                         # other sender
    c = kept(1, 1, 2)                         # reverse direction
    d = kept(2, 2, 1)                         # other seed
    n = 4000
    for other in (b, c, d):
        assert other != a
        # independence: P(both kept) ~ 1/4
        both = len(set(a) & set(other))
        assert binomial_ok(both, n, 0.25)


def test_link_streams_do_not_depend_on_other_links_traffic():
    c = ImpairmentConfig(default=LinkSpec(loss=0.3), seed=9)
    p1, p2 = ReceivePath(1, c), ReceivePath(1, c)
    for k in range(2000):
        p1.offer(2, k, k * PERIOD)
        p2.offer(3, -k, k * PERIOD)  # interleaved traffic from another sender
        p2.offer(2, k, k * PERIOD)
    a = [m for s, m in p1.ready(1e9)]
    b = [m for s, m in p2.ready(1e9) if s == 2]
    assert a == b


def test_seed_is_stable_across_processes():
    # The stream is derived from SeedSequence([seed, sender, receiver]), not from hash():
    # these drops are fixed forever (regenerate only with a documented format change).
    p = ReceivePath(1, ImpairmentConfig(default=LinkSpec(loss=0.5), seed=42))
    kept = [m for _, _, m in run(p, 2, 32)]
    assert kept == [0, 2, 6, 7, 8, 10, 14, 16, 19, 22, 25, 27, 28, 29, 30]


# -- burst -------------------------------------------------------------------------------------

def runs_of_losses(delivered, n):
    kept = set(delivered)
    runs, cur = [], 0
    for k in range(n):
        if k in kept:
            if cur:
                runs.append(cur)
            cur = 0
        else:
            cur += 1
    if cur:
        runs.append(cur)
    return runs


def test_burst_loss_gives_runs_with_mean_length_one_over_p_exit():
    n, p_enter, p_exit = 50000, 0.02, 0.2
    p = ReceivePath(1, ImpairmentConfig(default=LinkSpec(burst=BurstSpec(p_enter, p_exit)),
                                        seed=3))
    got = [m for _, _, m in run(p, 2, n)]
    runs = runs_of_losses(got, n)
    mean = sum(runs) / len(runs)
    assert abs(mean - 1 / p_exit) < 0.1 * (1 / p_exit)
    frac = p.stats()["2->1"]["dropped_burst"] / n
    stationary = p_enter / (p_enter + p_exit)
    assert abs(frac - stationary) < 0.2 * stationary
    # Bernoulli loss with the same rate would give runs of mean 1/(1-loss) ~ 1.1
    q = ReceivePath(1, ImpairmentConfig(default=LinkSpec(loss=stationary), seed=3))
    runs_b = runs_of_losses([m for _, _, m in run(q, 2, n)], n)
    assert sum(runs_b) / len(runs_b) < 1.3


def test_burst_loss_good_and_bad_probabilities():
    b = BurstSpec(p_enter=0.0, p_exit=1.0, loss_bad=1.0, loss_good=0.25)  # always good
    p = ReceivePath(1, ImpairmentConfig(default=LinkSpec(burst=b), seed=4))
    n = 20000
    run(p, 2, n)
    assert binomial_ok(p.stats()["2->1"]["dropped_burst"], n, 0.25)
    b = BurstSpec(p_enter=1.0, p_exit=0.0, loss_bad=0.5)  # bad from the first message on
    p = ReceivePath(1, ImpairmentConfig(default=LinkSpec(burst=b), seed=4))
    run(p, 2, n)
    assert binomial_ok(p.stats()["2->1"]["dropped_burst"], n, 0.5)


# -- latency, jitter, reorder, duplicate -------------------------------------------------------

def test_latency_and_jitter_delivery_times_in_range_and_ordered():
    lat, jit = 0.05, 0.03
    p = ReceivePath(1, ImpairmentConfig(default=LinkSpec(latency=lat, jitter=jit), seed=8))
    sent = {}
    for k in range(5000):
        t = k * 0.001
        sent[k] = t
        p.offer(2, k, t)
    assert p.stats()["2->1"]["delayed"] == 5000
    due = sorted((e[0], e[3]) for e in p._heap)
    delays = [d - sent[k] for d, k in due]
    assert min(delays) >= lat - 1e-12 and max(delays) < lat + jit
    assert max(delays) - min(delays) > 0.9 * jit  # uses the whole range
    # delivered in delivery-time order, each only once it is due
    out, step = [], 0.0005
    t = 0.0
    while p.pending:
        for s, k in p.ready(t):
            assert t >= sent[k] + lat - 1e-12
            out.append((sent[k], k))
        t += step
    assert [k for _, k in due] == [k for _, k in out]


def test_fixed_latency_preserves_order_and_delivers_exactly_on_time():
    p = ReceivePath(1, ImpairmentConfig(default=LinkSpec(latency=0.1)))
    for k in range(10):
        p.offer(2, k, k * 0.02)
    assert p.next_due() == pytest.approx(0.1)
    assert p.ready(0.0999999) == []
    assert p.ready(0.1) == [(2, 0)]
    assert [m for _, m in p.ready(10)] == list(range(1, 10))
    assert p.next_due() is None


def test_reorder_actually_reorders():
    for spec in (LinkSpec(reorder=0.1), LinkSpec(latency=0.01, jitter=0.005, reorder=0.1)):
        p = ReceivePath(1, ImpairmentConfig(default=spec, seed=1))
        got = [m for _, _, m in run(p, 2, 2000)]
        assert sorted(got) == list(range(2000))  # nothing lost
        inversions = sum(1 for a, b in zip(got, got[1:]) if b < a)
        assert inversions > 100


def test_no_reorder_without_reorder_even_with_zero_jitter():
    p = ReceivePath(1, ImpairmentConfig(default=LinkSpec(latency=0.03), seed=1))
    got = [m for _, _, m in run(p, 2, 500)]
    assert got == list(range(500))
    # jitter smaller than the message period never reorders either
    p = ReceivePath(1, ImpairmentConfig(default=LinkSpec(latency=0.03, jitter=0.019), seed=1))
    assert [m for _, _, m in run(p, 2, 500)] == list(range(500))


def test_jitter_larger_than_the_period_reorders():
    # each copy's delay is drawn independently (like netem): jitter > period reorders
    p = ReceivePath(1, ImpairmentConfig(default=LinkSpec(jitter=0.1), seed=1))
    got = [m for _, _, m in run(p, 2, 500)]
    assert sorted(got) == list(range(500)) and got != list(range(500))


def test_duplicate_delivers_twice():
    p = ReceivePath(1, ImpairmentConfig(default=LinkSpec(duplicate=1.0)))
    assert run(p, 2, 3) and p.stats()["2->1"]["duplicated"] == 3
    p = ReceivePath(1, ImpairmentConfig(default=LinkSpec(duplicate=1.0)))
    p.offer(2, "m", 0.0)
    assert p.ready(0.0) == [(2, "m"), (2, "m")]
    n, dup = 20000, 0.1
    p = ReceivePath(1, ImpairmentConfig(default=LinkSpec(duplicate=dup), seed=2))
    got = run(p, 2, n)
    c = p.stats()["2->1"]
    assert len(got) == n + c["duplicated"] == c["delivered"]
    assert binomial_ok(c["duplicated"], n, dup)


# -- partitions --------------------------------------------------------------------------------

def delivered_pairs(groups, oneway, ids=(1, 2, 3, 4, 5)):
    paths = {r: ReceivePath(r) for r in ids}
    for path in paths.values():
        path.set_partition(groups, oneway)
    for s in ids:
        for r in ids:
            if s != r:
                paths[r].offer(s, (s, r), 0.0)
    return {m for r in ids for _, m in paths[r].ready(0.0)}, paths


def test_two_way_partition_drops_between_groups_both_ways():
    got, paths = delivered_pairs([{1, 2}, {3}], False)  # rest: {4, 5}
    expect = {(1, 2), (2, 1), (4, 5), (5, 4)}
    assert got == expect
    assert paths[3].stats()["1->3"]["dropped_partition"] == 1


def test_one_way_partition_blocks_earlier_groups_towards_later_ones():
    got, _ = delivered_pairs([{1, 2}, {3}], True)  # ranks: {1,2}=0, {3}=1, rest {4,5}=2
    expect = set()
    for s in range(1, 6):
        for r in range(1, 6):
            rank = lambda i: 0 if i in (1, 2) else 1 if i == 3 else 2  # noqa: E731
            if s != r and rank(s) >= rank(r):
                expect.add((s, r))
    assert got == expect
    assert (3, 1) in got and (1, 3) not in got and (4, 3) in got and (3, 4) not in got


def test_partition_rules():
    p = Partition([{1}, {2}], oneway=True)
    assert p.blocks(1, 2) and not p.blocks(2, 1) and p.blocks(2, 9) and not p.blocks(9, 1)
    assert not Partition([{1}, {2}]).blocks(7, 8)  # both in the rest
    with pytest.raises(ValueError):
        Partition([{1, 2}, {2}])
    assert Partition([[3, 1]], True).to_dict() == {"groups": [[1, 3]], "oneway": True}


def test_heal_restores_delivery_and_partition_uses_no_rng():
    p = ReceivePath(1, ImpairmentConfig(default=LinkSpec(loss=0.5), seed=6))
    q = ReceivePath(1, ImpairmentConfig(default=LinkSpec(loss=0.5), seed=6))
    p.set_partition([{1}, {2}])
    for k in range(100):
        p.offer(2, k, 0.0)
    assert p.ready(1.0) == [] and p.stats()["2->1"]["dropped_partition"] == 100
    p.heal()
    assert p.partition is None
    a = [m for _, _, m in run(p, 2, 500)]
    b = [m for _, _, m in run(q, 2, 500)]
    assert a == b  # the partition consumed no draws


def test_partition_then_heal_on_pass_through_path():
    p = ReceivePath(1)
    p.offer(2, "a", 0.0)
    p.set_partition([{2}])
    p.offer(2, "b", 0.0)
    p.offer(3, "c", 0.0)  # 3 and 1 are both in the rest
    assert p.ready(0.0) == [(2, "a"), (3, "c")]
    p.heal()
    p.offer(2, "d", 0.1)
    assert p.ready(0.1) == [(2, "d")]


# -- update ------------------------------------------------------------------------------------

def test_update_mid_run_changes_impairments_and_keeps_scheduled_messages():
    p = ReceivePath(1, ImpairmentConfig(default=LinkSpec(latency=0.5), seed=1))
    p.offer(2, "slow", 0.0)                               # due 0.5
    p.update(ImpairmentConfig(seed=1))                    # clean from now on
    p.offer(2, "fast", 0.1)                               # due 0.1 (heap not empty: heap)
    assert p.ready(0.1) == [(2, "fast")]
    assert p.ready(0.5) == [(2, "slow")]
    p.offer(2, "x", 0.6)
    assert p.ready(0.6) == [(2, "x")]
    p.update(ImpairmentConfig(default=LinkSpec(loss=1.0), seed=1))
    for k in range(10):
        p.offer(2, k, 1.0)
    assert p.ready(2.0) == []
    c = p.stats()["2->1"]
    assert c["dropped_loss"] == 10 and c["offered"] == 13 and c["delivered"] == 3


def test_update_continues_streams_unless_seed_changes():
    c = ImpairmentConfig(default=LinkSpec(loss=0.5), seed=1)
    p, q = ReceivePath(1, c), ReceivePath(1, c)
    a1 = [m for *_, m in run(p, 2, 100)]
    p.update(ImpairmentConfig(default=LinkSpec(loss=0.5), seed=1))  # same seed: continue
    a2 = [m + 100 for *_, m in run(p, 2, 100, t0=10)]
    assert a1 + a2 == [m for *_, m in run(q, 2, 200)]
    p.update(ImpairmentConfig(default=LinkSpec(loss=0.5), seed=2))  # reseeded
    r = ReceivePath(1, ImpairmentConfig(default=LinkSpec(loss=0.5), seed=2))
    assert [m for *_, m in run(p, 2, 100, t0=100)] == [m for *_, m in run(r, 2, 100)]


def test_update_to_link_override_only_affects_that_link():
    p = ReceivePath(1)
    p.update(ImpairmentConfig(links={"2->1": LinkSpec(loss=1.0)}))
    p.offer(2, "a", 0.0)
    p.offer(3, "b", 0.0)
    assert p.ready(0.0) == [(3, "b")]


def test_stats_json_able_and_keyed_by_link():
    p = ReceivePath(4, ImpairmentConfig(default=LinkSpec(loss=0.1, duplicate=0.1,
                                                         latency="1ms"), seed=1))
    run(p, 2, 300)
    run(p, 7, 300)
    s = p.stats()
    assert set(s) == {"2->4", "7->4"}
    json.dumps(s)
    tot = p.totals()
    assert tot["offered"] == 600
    for c in s.values():
        assert c["offered"] == c["dropped_loss"] + c["dropped_burst"] + c["dropped_partition"] \
            + c["delivered"] - c["duplicated"]
    assert p.counters(99)["offered"] == 0


def test_property_random_configs_conserve_messages():
    rng = random.Random(5)
    for trial in range(40):
        spec = LinkSpec(loss=rng.choice([0, 0.3]), latency=rng.choice([0, 0.01]),
                        jitter=rng.choice([0, 0.02]), duplicate=rng.choice([0, 0.2]),
                        reorder=rng.choice([0, 0.2]),
                        burst=rng.choice([None, BurstSpec(0.05, 0.3)]))
        p = ReceivePath(1, ImpairmentConfig(default=spec, seed=trial))
        out = run(p, 2, 300)
        c = p.stats()["2->1"]
        assert c["delivered"] == len(out)
        assert c["offered"] + c["duplicated"] == (c["delivered"] + c["dropped_loss"]
                                                  + c["dropped_burst"])
        times = [t for t, _, _ in out]
        assert times == sorted(times)


def test_from_dict_fuzz_raises_only_value_error():
    rng = random.Random(17)
    atoms = [None, True, -1, 0, 0.5, 2, 1e400, "5ms", "x", "10%", [], [1], {}, {"p_enter": 0.1}]
    keys = ["default", "links", "skew", "seed", "loss", "latency", "jitter", "duplicate",
            "reorder", "burst", "p_enter", "p_exit", "1->2", "2", "bogus"]

    def value(depth):
        if depth > 2 or rng.random() < 0.5:
            return rng.choice(atoms)
        return {rng.choice(keys): value(depth + 1) for _ in range(rng.randrange(4))}

    ok = 0
    for _ in range(3000):
        spec = value(0)
        try:
            c = ImpairmentConfig.from_dict(spec)
        except ValueError:
            continue
        ok += 1
        assert ImpairmentConfig.from_dict(c.to_dict()) == c
    assert ok > 10


# -- bounded whatever the peers send (issue 9) ---------------------------------------------------

def _conserved(c):
    return c["offered"] + c["duplicated"] == (c["delivered"] + c["dropped_loss"]
                                              + c["dropped_burst"] + c["dropped_partition"]
                                              + c["dropped_queue"])


@pytest.mark.parametrize("bad", [0, -1, 65536, 2 ** 40, None, 1.0, True, "3"])
def test_a_sender_id_that_names_no_robot_gets_no_stream(bad):
    p = ReceivePath(1, ImpairmentConfig(default=LinkSpec(loss=0.5), seed=1))
    p.offer(bad, b"x", 0.0)
    p.offer(2, b"y", 0.0)
    assert p.rejected_sender == 1 and set(p.stats()) == {"2->1"}


def test_a_flood_of_distinct_ids_keeps_at_most_max_links_streams_and_the_live_peers():
    # Issue 9: one stream (random generator, counters) per sender id ever seen. Now the less
    # recently offered half of the streams makes room; the peers that keep talking keep theirs.
    p = ReceivePath(1, ImpairmentConfig(default=LinkSpec(loss=0.2, latency="5ms"), seed=3))
    got = []
    for k in range(5000):
        t = k * 0.001
        p.offer(2, ("peer", k), t)  # a real peer, every message
        p.offer(10 + k, ("flood", k), t)  # a new id each time
        got += [m for s, m in p.ready(t) if s == 2]
    got += [m for s, m in p.ready(1e9) if s == 2]
    assert len(p._links) <= impair.MAX_LINKS and p.evicted_links >= 5000 + 1 - impair.MAX_LINKS
    assert "2->1" in p.stats() and p.stats()["2->1"]["offered"] == 5000  # never evicted
    tot = p.totals()
    assert tot["offered"] == 10000 and _conserved(tot)  # the evicted streams' counts stay
    assert 0.7 * 5000 < len(got) < 0.9 * 5000  # the peer's own loss, nothing else
    # the same peer's stream is the same with or without the flood (its own seeded stream)
    q = ReceivePath(1, ImpairmentConfig(default=LinkSpec(loss=0.2, latency="5ms"), seed=3))
    alone = []
    for k in range(5000):
        q.offer(2, ("peer", k), k * 0.001)
        alone += [m for _s, m in q.ready(k * 0.001)]
    alone += [m for _s, m in q.ready(1e9)]
    assert got == alone


def test_a_path_given_its_senders_keeps_streams_for_them_only():
    p = ReceivePath(1, senders=[2, 3])
    for s in (2, 3, 4, 5000):
        p.offer(s, b"m", 0.0)
    assert [s for s, _ in p.ready(0.0)] == [2, 3]
    assert p.rejected_sender == 2 and p.bounds()["links"] == 2


def test_a_peer_at_a_hundred_times_the_rate_cannot_grow_a_queue():
    # 50 ms of latency: an honest peer at 50 Hz has 2-3 messages in flight; one at 100 times the
    # rate would have 250 -- and any number at a higher rate still. Each link holds at most
    # max_pending_per_link; the others are not crowded out.
    cap = 64
    p = ReceivePath(1, ImpairmentConfig(default=LinkSpec(latency="50ms"), seed=1),
                    max_pending_per_link=cap, max_pending=200)
    honest, most = [], 0
    for k in range(20000):
        t = k * 0.0002  # 5000 Hz from peer 9 ...
        p.offer(9, k, t)
        if k % 100 == 0:  # ... 50 Hz from peers 2..4
            for s in (2, 3, 4):
                p.offer(s, k, t)
        most = max(most, p.pending)
        honest += [s for s, _ in p.ready(t) if s != 9]
    honest += [s for s, _ in p.ready(1e9) if s != 9]
    assert most <= cap + 3 * 4
    c = p.stats()
    # it gets through at most cap messages per 50 ms of latency: 5120 of its 20000 in 4 s
    assert 14000 < c["9->1"]["dropped_queue"] < 16000 and _conserved(c["9->1"])
    assert len(honest) == 3 * 200 and all(c[f"{s}->1"]["dropped_queue"] == 0 for s in (2, 3, 4))


def test_a_pass_through_path_holds_at_most_the_cap_of_one_link_between_two_reads():
    p = ReceivePath(1, max_pending_per_link=100)
    for k in range(1000):
        p.offer(7, k, 0.0)
    p.offer(8, "other", 0.0)
    out = p.ready(0.0)
    assert [m for s, m in out if s == 7] == list(range(100)) and (8, "other") in out
    assert p.stats()["7->1"]["dropped_queue"] == 900
    for k in range(50):  # the cap is per read: the next tick takes as many again
        p.offer(7, k, 0.02)
    assert len(p.ready(0.02)) == 50


def test_an_evicted_stream_still_delivers_what_it_had_scheduled_and_counts_it():
    p = ReceivePath(1, ImpairmentConfig(default=LinkSpec(latency="10ms"), seed=1), max_links=2)
    p.offer(2, "a", 0.0)
    p.offer(3, "b", 0.0)
    p.offer(4, "c", 0.0)  # evicts 2's stream, whose message is still in flight
    assert p.evicted_links == 1 and set(p.stats()) == {"3->1", "4->1"}
    assert sorted(p.ready(1.0)) == [(2, "a"), (3, "b"), (4, "c")]
    tot = p.totals()
    assert tot["offered"] == 3 and tot["delivered"] == 3
