"""Online weighted decision stumps, stored as one bank so a whole ensemble is vectorised.

A stump looks at ONE feature. For every feature it keeps, per class, the weighted count, sum
and sum of squares of the values it was shown. With a variance pooled over the classes the
class posteriors along a feature are 1-D Gaussians sharing a width, so for two classes the
decision is a single threshold between the class means (the online stump of Grabner & Bischof
2006); for C classes the axis is cut into C intervals. The stump answers with the feature that
separates the classes best so far, by Fisher's ratio (between-class over pooled within-class
scatter), which the kept sums give in closed form — nothing else has to be remembered.

:class:`StumpBank` holds L such stumps as one array of sums, so an ensemble's answers for a whole
frame are a fixed handful of numpy operations, whatever L and the number of people. It learns
three ways, each adding the same per-sample sums and judging with the same function, so they
agree bit for bit:

* :meth:`StumpBank.learn` — every stump learns every sample with its own weight, in one matrix
  product (the identifier's frame);
* :meth:`StumpBank.lookahead` — each stump's answer on a sample after it learnt k copies of it,
  for several k at once, changing nothing (Oza's step for one sample needs the answer after the
  k copies before the next stump's k can be drawn);
* :meth:`StumpBank.stream` — one stump learns a sequence of samples in order, and its answer on
  each right after learning it comes out of one cumulative sum over the sequence (Oza's steps
  for a whole stream, stump by stump: the paper's initial training in one batch).

With two classes a stump's answer is a log-odds linear in its feature, bias + slope·(x − mid),
so scoring a frame is one gather of the chosen features and a few array operations.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.special import expit

from workstation_side.identifier.learners.base import FeatureVector, OnlineClassifier, as_matrix, as_vector, softmax

ABSTAIN, WRONG, RIGHT = 0, -1, 1
_TINY = 1e-300  # divisor where a weight is 0: the sums there are 0 too, so the quotient is 0


def _class_sum(a: np.ndarray, axis: int = 0) -> np.ndarray:
    """Sum over the class axis; for two classes one addition, the same value as ``sum``."""
    if a.shape[axis] == 2:
        return a[(slice(None),) * axis + (0,)] + a[(slice(None),) * axis + (1,)]
    return a.sum(axis=axis)


def _fisher(stats: np.ndarray, var_floor: float) -> tuple[np.ndarray, ...]:
    """Means (C, F, ...), pooled variances, Fisher ratios and total weights (F, ...) from sums (3, C, F, ...).

    Where a class has no weight its sums are 0, so its mean and scatter come out 0 without a mask; a
    feature nobody has seen gets ratio −1, below any seen feature's.
    """
    w, s1, s2 = stats
    mu = s1 / np.maximum(w, _TINY)
    wtot, sum1 = _class_sum(stats[:2], axis=1)
    safe_tot = np.maximum(wtot, _TINY)
    var = np.maximum(_class_sum(s2 - s1 * mu) / safe_tot, var_floor)
    grand = sum1 / safe_tot
    between = _class_sum(w * np.square(mu - grand)) / safe_tot
    return mu, var, np.where(wtot > 0, between / var, -1.0), wtot


def _judge(stats: np.ndarray, x0: np.ndarray, known: np.ndarray, y: np.ndarray, var_floor: float) -> np.ndarray:
    """RIGHT/WRONG/ABSTAIN (int8, shape (...)) of stumps with sums ``stats`` (3, C, F, ...) on samples
    ``x0``/``known`` (broadcastable to (F, ...)) of labels ``y`` (broadcastable to (...))."""
    mu, var, ratio, wtot = _fisher(stats, var_floor)
    f = np.argmax(ratio, axis=0)[None]                                          # (1, ...)
    pick = lambda a: np.take_along_axis(a, f, axis=0)[0]                        # noqa: E731  (F, ...) → (...)
    pick_c = lambda a: np.take_along_axis(a, f[None], axis=1)[:, 0]             # noqa: E731  (C, F, ...) → (C, ...)
    able = pick(np.broadcast_to(known, ratio.shape) & (wtot > 0))
    xf = pick(np.broadcast_to(x0, ratio.shape))
    with np.errstate(divide="ignore"):
        logits = np.log(pick_c(stats[0])) - (xf - pick_c(mu)) ** 2 / (2.0 * pick(var))
    right = np.argmax(logits, axis=0) == y
    return np.where(able, np.where(right, RIGHT, WRONG), ABSTAIN).astype(np.int8)


@dataclass(frozen=True)
class Samples:
    """Samples as the bank learns them, one column per sample: values with unknowns as 0 (F, S), which are
    known (F, S), labels (S,), and ``placed`` (3, C, F, S): each sample's moments (known, x, x²) in its
    class's slot, zeros in the others — what learning it once adds to the sums."""

    x0: np.ndarray
    known: np.ndarray
    y: np.ndarray
    placed: np.ndarray

    def increments(self, k: np.ndarray) -> np.ndarray:
        """What sample s adds with weight ``k[s]``, as sums (3, C, F, S)."""
        return self.placed * k


@dataclass(frozen=True)
class BinaryScores:
    """What a two-class bank said about a frame: each stump's log-odds of class 1 (N, L), and which stumps
    could answer (N, L) (a known feature and something learnt). :meth:`StumpBank.answers` reuses it."""

    X: np.ndarray
    log_odds: np.ndarray
    able: np.ndarray


class StumpBank:
    """L online decision stumps over F features and C classes, learnt and queried together.

    The sums are one (3, C, F, L) array — Σ weight, Σ w·x, Σ w·x² per class, feature and learner
    (``w``, ``s1``, ``s2`` are views of shape (C, F, L)) — laid out so that every operation on them
    runs over contiguous memory and learning a frame is one matrix product.
    """

    def __init__(self, n_learners: int, n_features: int, n_classes: int = 2, *, var_floor: float = 1e-4) -> None:
        self.shape = (n_learners, n_features, n_classes)
        self.var_floor = var_floor
        self._stats = np.zeros((3, n_classes, n_features, n_learners))
        self.w, self.s1, self.s2 = self._stats            # views
        self._rows = np.arange(n_learners)
        self._classes = np.arange(n_classes, dtype=np.intp)[:, None]
        self._params = np.empty((4, n_features, n_learners))  # per feature and stump: bias, slope, mid, weight
        self._refresh()

    @property
    def n_learners(self) -> int:
        return self.shape[0]

    @property
    def binary(self) -> bool:
        return self.shape[2] == 2

    # -- samples ----------------------------------------------------------------------------------
    def samples(self, X: np.ndarray, Y: np.ndarray) -> Samples:
        """(S, F) values (NaN = unknown) and (S,) labels as the bank learns them."""
        XT = np.atleast_2d(X).T
        Y = np.asarray(Y, dtype=np.intp).reshape(-1)
        moments = np.empty((3,) + XT.shape)
        known = XT == XT
        x0 = np.where(known, XT, 0.0)
        moments[0], moments[1] = known, x0
        np.multiply(x0, x0, out=moments[2])
        onehot = (self._classes == Y).astype(np.float64)                  # (C, S)
        return Samples(x0, known, Y, moments[:, None] * onehot[:, None, :])

    # -- what answers need ------------------------------------------------------------------------
    def _refresh(self) -> None:
        """Recompute what answers need (each stump's chosen feature and its parameters) after learning."""
        mu, var, ratio, wtot = self._fit = _fisher(self._stats, self.var_floor)
        self._f = f = np.argmax(ratio, axis=0)
        self._general = None
        if self.binary:
            P = self._params
            with np.errstate(divide="ignore", invalid="ignore"):
                logw = np.log(self.w)
                np.subtract(logw[1], logw[0], out=P[0])
            np.divide(np.subtract(mu[1], mu[0]), var, out=P[1])
            np.multiply(np.add(mu[0], mu[1]), 0.5, out=P[2])
            P[3] = wtot
            chosen = P[:, f, self._rows]                                     # (4, L)
            self._bias, self._slope, self._mid = chosen[0], chosen[1], chosen[2]
            self._seen_f = chosen[3] > 0
        else:
            self._seen_f = wtot[f, self._rows] > 0

    def _general_params(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """log class weights (L, C), class means (L, C) and 1/(2σ²) (L,) of each stump's chosen feature."""
        if self._general is None:
            mu, var, _, _ = self._fit
            f, r = self._f, self._rows
            with np.errstate(divide="ignore"):
                self._general = (np.log(self.w[:, f, r]).T, mu[:, f, r].T, 0.5 / var[f, r])
        return self._general

    def chosen_features(self) -> np.ndarray:
        """The feature each stump currently answers with, shape (L,)."""
        return self._f.copy()

    # -- answers ----------------------------------------------------------------------------------
    def proba(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Per-learner class probabilities (N, L, C) and which learners could answer (N, L)."""
        logw, mu, inv2var = self._general_params()
        xm = X[:, self._f]                                                   # (N, L)
        valid = self._seen_f & ~np.isnan(xm)
        d = np.where(valid, xm, 0.0)[..., None] - mu
        p = softmax(logw - d * d * inv2var[:, None])
        return np.where(valid[..., None], p, 1.0 / self.shape[2]), valid

    def binary_scores(self, X: np.ndarray) -> BinaryScores:
        """Each stump's log-odds of class 1 on every row of X (two classes only): NaN where it cannot answer."""
        xm = X.take(self._f, axis=1)
        return BinaryScores(X, self._bias + self._slope * (xm - self._mid), (xm == xm) & self._seen_f)

    def binary_vote(self, scores: BinaryScores, alpha: np.ndarray) -> np.ndarray:
        """P(class 1) (N,): Σ_l α_l p_l / Σ_l α_l over the stumps that answered; ½ where none did."""
        p1 = np.where(scores.able, expit(scores.log_odds), 0.0)
        den = scores.able @ alpha
        return np.divide(p1 @ alpha, den, out=np.full(len(den), 0.5), where=den > 0)

    def answers(self, X: np.ndarray, Y: np.ndarray, scores: BinaryScores | None = None) -> np.ndarray:
        """RIGHT/WRONG/ABSTAIN of every learner on every sample as the bank is now, (S, L) int8.

        ``scores`` (two classes): :meth:`binary_scores` of this X, if the frame was just scored."""
        Y = np.asarray(Y).reshape(-1, 1)
        if self.binary:
            s = scores if scores is not None and scores.X is X else self.binary_scores(X)
            right = (s.log_odds > 0) == (Y == 1)
            able = s.able
        else:
            p, able = self.proba(X)
            right = np.argmax(p, axis=-1) == Y
        return np.where(able, np.where(right, RIGHT, WRONG), ABSTAIN).astype(np.int8)

    # -- learning ---------------------------------------------------------------------------------
    def lookahead(self, samples: Samples, ks: np.ndarray, learners: np.ndarray | None = None) -> np.ndarray:
        """RIGHT/WRONG/ABSTAIN of each learner on the first sample after it learnt it with weight k.

        ``ks`` (K,). Returns int8 (L', K) for the selected learners (all by default). Nothing changes.
        """
        sel = slice(None) if learners is None else np.asarray(learners)
        inc = samples.placed[..., :1] * np.asarray(ks, dtype=np.float64)               # (3, C, F, K)
        out = _judge(self._stats[..., None, sel] + inc[..., None], samples.x0[:, :1, None],
                     samples.known[:, :1, None], samples.y[0], self.var_floor)           # (K, L')
        return out.T

    def learn(self, samples: Samples, weights: np.ndarray) -> None:
        """Learner l learns sample s with weight ``weights[s, l]`` (0 = not at all), all in one update."""
        S = len(samples.y)
        K = np.asarray(weights, dtype=np.float64).reshape(S, -1)
        self._stats += (samples.placed.reshape(-1, S) @ K).reshape(self._stats.shape)
        self._refresh()

    def stream(self, learner: int, samples: Samples, k: np.ndarray) -> np.ndarray:
        """Learner ``learner`` learns the samples in order, sample s with weight ``k[s]``; returns its
        RIGHT/WRONG/ABSTAIN on each sample right after learning it (S,). Call :meth:`settle` when done."""
        seq = np.concatenate([self._stats[..., learner, None], samples.increments(np.asarray(k, dtype=np.float64))],
                             axis=-1)                                               # (3, C, F, S+1)
        np.cumsum(seq, axis=-1, out=seq)                                            # the sums after each sample
        self._stats[..., learner] = seq[..., -1]
        return _judge(seq[..., 1:], samples.x0, samples.known, samples.y, self.var_floor)

    def settle(self) -> None:
        """Make answers reflect what :meth:`stream` learnt."""
        self._refresh()


class DecisionStump(OnlineClassifier):
    """One online weighted decision stump with the river-like API (a bank of one)."""

    def __init__(self, n_features: int, n_classes: int = 2, *, var_floor: float = 1e-4) -> None:
        super().__init__(n_features, n_classes)
        self.bank = StumpBank(1, n_features, n_classes, var_floor=var_floor)

    def learn_one(self, x: FeatureVector, y: int, w: float = 1.0) -> None:
        v = as_vector(x, self.n_features)
        self.bank.learn(self.bank.samples(v, [self._check_label(y)]), np.array([[w]]))

    def predict_proba_many(self, X: np.ndarray) -> np.ndarray:
        p, _ = self.bank.proba(as_matrix(X, self.n_features))
        return p[:, 0, :]

    def verdict_one(self, x: np.ndarray, y: int) -> int:
        v = as_vector(x, self.n_features)
        return int(self.bank.answers(v[None, :], np.array([self._check_label(y)]))[0, 0])

    @property
    def feature(self) -> int:
        """The feature the stump currently splits on."""
        return int(self.bank.chosen_features()[0])
