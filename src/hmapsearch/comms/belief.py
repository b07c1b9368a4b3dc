"""One vehicle's belief: its own density, search map (eq. 12) and static prior, made of the looks
it knows — its own and those that reached it.

Looks that arrive late are merged exactly: the belief keeps the state it had before each of the
last ``window`` steps; a look of step ``j`` heard at step ``k > j`` rewinds to step ``j`` and
replays the steps ``j .. k - 1`` with the looks now known, each step's looks in the shared
loop's order (by vehicle, each vehicle's footprint row by row). The diffusion draws nothing, so
the replayed belief is the one the look would have given on time, to the last bit. A look older
than the window is applied at the step it arrives, as if it had been made then (the one
approximation; the default window, ``latency + period``, holds every look the channel can
deliver). The static prior is cleared at the looked-at cells whenever they arrive, which is
exact at any delay (eq. 12's ``Mp ⊙ Ms`` with ``Ms`` 0 or 1 commutes).

Beliefs are shared while they agree (:func:`apply_looks`): vehicles that have heard the same
looks in the same steps hold one :class:`Belief` object, advanced once a step; the first step
in which a vehicle hears a set of looks the others of its group do not, it gets a copy of its
own (copy on write; the copy shares the kept history, which is never written in place).
Beliefs that agree again are shared again (:func:`merge_agreeing`, before and after every
step's advance): when the delayed looks have arrived, or at a broadcast that tells every vehicle
everything, vehicles with equal beliefs go back to one object (before the advance when they
would replay the same looks from equal states, so that the replay runs once). A belief is a
function of the looks heard step by step, so sharing changes no bit (a test).
"""

from __future__ import annotations

import numpy as np

_NO_LOOKS = np.zeros((0, 2), dtype=np.int64)
_MIX = np.uint64(0x9E3779B97F4A7C15)  # odd: multiplying by it is a bijection mod 2**64


def _cells_hash(flat: np.ndarray) -> int:
    """An order-free hash of a set of flat cell indices (XOR of their mixed values)."""
    return int(np.bitwise_xor.reduce((flat.astype(np.uint64) + np.uint64(1)) * _MIX))


class Belief:
    """The belief of one vehicle (``density``: a converging vehicle, which plans on it)."""

    def __init__(self, P, model_stepper, *, density: bool, window: int, rng) -> None:
        self.mp = P.start.mp.copy()
        self.window = window
        self.density = density
        #: step -> {(sender, step made): cells} of the looks without a find it knows
        self.looks: dict[int, dict[tuple[int, int], np.ndarray]] = {}
        self.k = 0
        self.late = 0  # looks older than the window, applied when they arrived
        self._dirty: int | None = None
        #: order-free hashes: of the looks applied, by the step they were applied in (never
        #: undone), and of the cells of ``mp`` cleared by the looks the density does not take
        #: (a drive-search vehicle's: a function of its ``mp``; a false alarm's)
        self._looks_hash = 0
        self._mp_hash = 0
        self._hist: dict[int, tuple[np.ndarray, np.ndarray]] = {}
        self._dp = P.density
        self._step = model_stepper
        self._rng = rng
        if density:
            self.ds = model_stepper.start(P.density, P.start.p0, rng)
            self.msm = P.start.msm.copy()

    @property
    def p(self) -> np.ndarray:
        """The density now (a view)."""
        return self.ds.buf[self.ds.cur[0]]

    def copy(self) -> Belief:
        """A belief of its own, equal to this one (the kept states are shared: they are
        replaced, never written in place)."""
        new = object.__new__(Belief)
        new.__dict__.update(self.__dict__)
        new.mp = self.mp.copy()
        new.looks = {j: dict(known) for j, known in self.looks.items()}
        new._hist = dict(self._hist)
        if self.density:
            new.ds = type(self.ds)(*(a.copy() for a in self.ds))
            new.msm = self.msm.copy()
        return new

    def add(self, sender: int, j: int, cells: np.ndarray, mobile: bool) -> None:
        """A look of ``sender`` at step ``j`` (its footprint ``cells``) is known now."""
        if cells.size:
            r, c = cells[:, 0], cells[:, 1]
            if not (mobile and self.density):  # a look the density does not take
                was = self.mp[r, c]
                if was.any():
                    new = np.unique((r * self.mp.shape[1] + c)[was != 0.0])
                    self._mp_hash ^= _cells_hash(new)
            self.mp[r, c] = 0.0
        if not (mobile and self.density):
            return
        at = j if j >= self.k or j in self._hist else self.k
        known = self.looks.setdefault(at, {})
        if (sender, j) in known:
            return  # heard twice (relayed)
        known[(sender, j)] = cells
        self._looks_hash ^= hash((at, sender, j))
        if at < self.k:
            self._dirty = at if self._dirty is None else min(self._dirty, at)
        elif at != j:
            self.late += 1

    def sensed(self, j: int) -> np.ndarray:
        """The cells looked at without a find in step ``j`` as the shared loop lists them."""
        known = self.looks.get(j)
        if not known:
            return _NO_LOOKS
        seen: set[tuple[int, int]] = set()
        out = []
        for key in sorted(known):
            for i, c in known[key].tolist():
                if (i, c) not in seen:
                    seen.add((i, c))
                    out.append((i, c))
        return np.array(out, dtype=np.int64).reshape(-1, 2)

    def key(self) -> tuple:
        """Equal for equal beliefs (cheap: no array is read); :meth:`agrees` says whether
        two beliefs of one key are equal."""
        return self.density, self.k, self._dirty, self.late, self._looks_hash, self._mp_hash

    def agrees(self, other: Belief) -> bool:
        """Whether ``other`` is this belief, array for array, at the same point of a step
        (both before :meth:`advance` with the same looks heard, or both after): the static
        prior, the density and search map (unless a replay will overwrite them), the kept
        states up to the one a replay starts from and the looks it replays. The density's second
        buffer is scratch."""
        if self.key() != other.key() or not np.array_equal(self.mp, other.mp):
            return False
        if not self.density:
            return True
        if ({j: set(d) for j, d in self.looks.items()}
                != {j: set(d) for j, d in other.looks.items()}
                or self._hist.keys() != other._hist.keys()):
            return False
        pairs = [(self.ds.stats, other.ds.stats)]
        if self._dirty is None:
            pairs += [(self.p, other.p), (self.msm, other.msm)]
        pairs += [(a, b) for j in self._hist if self._dirty is None or j <= self._dirty
                  for a, b in zip(self._hist[j], other._hist[j], strict=True)]
        return all(a is b or np.array_equal(a, b) for a, b in pairs)

    def _advance_one(self, j: int) -> bool:
        self._hist[j] = (self.p.copy(), self.msm.copy())
        looks = self.sensed(j)
        return bool(self._step.advance(self._dp, self.ds, looks, looks.shape[0], self.msm,
                                       self._rng))

    def advance(self) -> bool:
        """Step ``k`` with every look known (replaying from the earliest late one); False when
        no mass is left."""
        if not self.density:
            self.k += 1
            return True
        k = self.k
        if self._dirty is not None:
            p, msm = self._hist[self._dirty]
            self.p[...] = p
            self.msm[...] = msm
            for j in range(self._dirty, k):
                if not self._advance_one(j):
                    return False
            self._dirty = None
        if not self._advance_one(k):
            return False
        self.k = k + 1
        for j in [j for j in self._hist if j < self.k - self.window]:
            del self._hist[j]
            self.looks.pop(j, None)  # no look can reach it exactly any more
        return True


def apply_looks(beliefs: list[Belief], heard: list[list[tuple[int, int, np.ndarray, bool]]],
                *, share: bool = True) -> None:
    """Vehicle ``v`` hears ``heard[v]`` (``(sender, step, cells, mobile)`` each) into
    ``beliefs[v]``. Vehicles sharing one belief that hear the same looks keep sharing it; each
    other set of looks heard within the group gets a copy (the set with the lowest vehicle
    keeps the object; every copy is taken before any look is added, so that no set leaks into
    another). ``share=False``: every vehicle has a belief of its own already."""
    groups: dict[int, dict[frozenset, list[int]]] = {}
    for v, looks in enumerate(heard):
        key = frozenset((s, j) for s, j, _, _ in looks) if share else frozenset({v})
        groups.setdefault(id(beliefs[v]), {}).setdefault(key, []).append(v)
    for by_key in groups.values():
        sets = list(by_key.values())
        base = beliefs[sets[0][0]]
        made = [base] + [base.copy() for _ in sets[1:]]
        for b, who in zip(made, sets, strict=True):
            for v in who:
                beliefs[v] = b
            for sender, j, cells, mobile in heard[who[0]]:
                b.add(sender, j, cells, mobile)


def merge_agreeing(beliefs: list[Belief]) -> int:
    """Vehicles whose beliefs are equal again hold one of them again (the lowest vehicle's
    object; the others let go), every belief at the same point of a step: before
    :meth:`Belief.advance` (beliefs that will replay the same looks from one shared state
    replay once) and after it. Returns how many objects were let go.

    Only beliefs of one :meth:`Belief.key` are compared, array for array
    (:meth:`Belief.agrees`): those that applied the same looks in the same steps (and with
    the looks the density does not take cleared the same cells of the static prior). Beliefs
    that agree only by coincidence of their floats (different looks, the same numbers) stay
    apart; sharing is for memory, never for bits."""
    kept: dict[tuple, list[Belief]] = {}
    into: dict[int, Belief] = {}
    for b in distinct(beliefs):
        same = kept.setdefault(b.key(), [])
        to = next((a for a in same if a.agrees(b)), None)
        if to is None:
            same.append(b)
        else:
            into[id(b)] = to
    for v, b in enumerate(beliefs):
        beliefs[v] = into.get(id(b), b)
    return len(into)


def belief_bytes(beliefs: list[Belief]) -> int:
    """Bytes of the arrays the beliefs hold (static prior, density state, search map and the
    kept history), each array counted once however many vehicles share it."""
    arrays: dict[int, int] = {}
    for b in distinct(beliefs):
        held = [b.mp, *(b.ds if b.density else ()), *((b.msm,) if b.density else ())]
        held += [a for state in b._hist.values() for a in state]
        for a in held:
            arrays.setdefault(id(a), a.nbytes)
    return sum(arrays.values())


def distinct(beliefs: list[Belief]) -> list[Belief]:
    """Each belief object once, in the order of the vehicles."""
    seen: dict[int, Belief] = {}
    for b in beliefs:
        seen.setdefault(id(b), b)
    return list(seen.values())
