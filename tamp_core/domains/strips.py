"""The STRIPS fragment of PDDL that the shipped domains are written in: read, grounded, replayed.

Why not unified-planning at run time: its planning engines (the grounder and the plan
validator) import ConfigSpace, which imports ``scipy.stats``, 1.5-2 s per process on the
2-core machine, seven times the planning time of an OP-3 solve; its parser alone is 0.3 s more.
The shipped domains use only typed STRIPS with negative preconditions, and the problems are
written by :func:`tamp_core.domains.problem_pddl`, so what is needed is small: a reader for
that fragment that refuses anything else by file, line and column, a grounder with
unified-planning's semantics, and the state transitions the validator replays.

unified-planning stays the reference: ``tests/domains/test_strips.py`` checks that this
grounder gives exactly the task unified-planning's ``up_grounder`` gives, and that the replay
agrees with its ``sequential_plan_validator``, on every family's problems.

The semantics, as unified-planning's grounder has them:

- a predicate no action's effect names is *static*: in a ground action its literals are
  evaluated in the initial state and dropped, and an action whose static literal is false is
  no action at all;
- a precondition keeps its literals in the domain's order, each once; an action that asks for
  an atom and its negation, or whose effects add and delete one atom, is no action;
- the atoms are every predicate over the objects (and constants) of its argument types.
"""

from __future__ import annotations

import itertools
import re
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path

Literal_ = tuple[str, bool]
"""A ground atom such as ``"at(a, start)"`` and the truth value asked of it (as
:data:`tamp_core.domains.Literal_`)."""

REQUIREMENTS = frozenset({":strips", ":typing", ":negative-preconditions"})
"""What the reader understands; a domain that requires more is refused."""

ROOT_TYPE = "object"


class PddlError(ValueError):
    """PDDL outside the fragment, or malformed: the message names the file, line and column."""


@dataclass(frozen=True)
class _Token:
    text: str
    line: int
    column: int


Sexp = _Token | list["Sexp"]


@dataclass(frozen=True)
class Term:
    """A literal's atom with its arguments still variables (``?o``) or names."""

    predicate: str
    args: tuple[str, ...]
    positive: bool

    def ground(self, binding: dict[str, str]) -> tuple[str, tuple[str, ...]]:
        return self.predicate, tuple(binding.get(a, a) for a in self.args)


@dataclass(frozen=True)
class Schema:
    """An action schema: typed parameters, a conjunction of literals before, literals after."""

    name: str
    parameters: tuple[tuple[str, str], ...]
    """``(variable, type)`` in the domain's order."""
    pre: tuple[Term, ...]
    effects: tuple[Term, ...]


@dataclass(frozen=True)
class Domain:
    name: str
    supertype: dict[str, str]
    """Each declared type's parent (``object`` at the root)."""
    constants: dict[str, str]
    """Each constant's type."""
    predicates: dict[str, tuple[str, ...]]
    """Each predicate's argument types, in declaration order."""
    actions: dict[str, Schema]
    """The schemas in declaration order."""

    @property
    def static(self) -> frozenset[str]:
        """The predicates no action's effect names: fixed by the initial state."""
        changed = {t.predicate for a in self.actions.values() for t in a.effects}
        return frozenset(self.predicates) - changed

    def is_a(self, kind: str, wanted: str) -> bool:
        while kind != wanted and kind != ROOT_TYPE:
            kind = self.supertype.get(kind, ROOT_TYPE)
        return kind == wanted


@dataclass(frozen=True)
class Task:
    """A problem of a domain: typed objects (constants included), initial atoms, goal."""

    domain: Domain
    name: str
    objects: dict[str, str]
    """Every object and constant with its type, the problem's objects in their order first."""
    init: frozenset[tuple[str, tuple[str, ...]]]
    goal: tuple[tuple[str, tuple[str, ...], bool], ...]

    def of_type(self, kind: str) -> list[str]:
        return [o for o, t in self.objects.items() if self.domain.is_a(t, kind)]


@dataclass(frozen=True)
class Ground:
    """A ground action: its schema, arguments and literals over ground atoms."""

    schema: str
    args: tuple[str, ...]
    pre: tuple[tuple[tuple[str, tuple[str, ...]], bool], ...]
    effects: tuple[tuple[tuple[str, tuple[str, ...]], bool], ...]


# --- reading -------------------------------------------------------------------------------


_TOKEN = re.compile(r"\s+|;[^\n]*|\(|\)|[^\s();]+")


def _tokens(text: str, source: str) -> Iterator[_Token]:
    line, start = 1, 0
    for match in _TOKEN.finditer(text):
        piece = match.group()
        if not piece.isspace() and not piece.startswith(";"):
            yield _Token(piece.lower(), line, match.start() - start + 1)
        breaks = piece.count("\n")
        if breaks:
            line += breaks
            start = match.start() + piece.rindex("\n") + 1


def _sexp(text: str, source: str) -> list[Sexp]:
    stack: list[list[Sexp]] = [[]]
    opened: list[_Token] = []
    for token in _tokens(text, source):
        if token.text == "(":
            stack.append([])
            opened.append(token)
        elif token.text == ")":
            if len(stack) == 1:
                raise PddlError(f"{source}:{token.line}:{token.column}: unbalanced ')'")
            done = stack.pop()
            opened.pop()
            stack[-1].append(done)
        else:
            stack[-1].append(token)
    if opened:
        where = opened[-1]
        raise PddlError(f"{source}:{where.line}:{where.column}: '(' is never closed")
    if len(stack[0]) != 1 or not isinstance(stack[0][0], list):
        raise PddlError(f"{source}: expected one (define ...)")
    return stack[0][0]


def _where(node: Sexp, source: str) -> str:
    while isinstance(node, list):
        if not node:
            return source
        node = node[0]
    return f"{source}:{node.line}:{node.column}"


def _word(node: Sexp, source: str, what: str) -> str:
    if not isinstance(node, _Token) or node.text in ("(", ")"):
        raise PddlError(f"{_where(node, source)}: expected {what}")
    return node.text


def _head(node: Sexp) -> str | None:
    return node[0].text if isinstance(node, list) and node and isinstance(node[0], _Token) else None


def _typed(items: list[Sexp], source: str, what: str) -> list[tuple[str, str]]:
    """``a b - t c`` as ``[(a, t), (b, t), (c, object)]``."""
    out: list[tuple[str, str]] = []
    pending: list[str] = []
    i = 0
    while i < len(items):
        word = _word(items[i], source, what)
        if word == "-":
            if i + 1 >= len(items) or not pending:
                raise PddlError(f"{_where(items[i], source)}: '-' needs names before, a type after")
            kind = _word(items[i + 1], source, "a type")
            out += [(name, kind) for name in pending]
            pending = []
            i += 2
            continue
        pending.append(word)
        i += 1
    return out + [(name, ROOT_TYPE) for name in pending]


def _unsupported(node: Sexp, source: str, what: str) -> PddlError:
    return PddlError(
        f"{_where(node, source)}: {what} is outside the STRIPS fragment this reader supports "
        f"(requirements {', '.join(sorted(REQUIREMENTS))}: conjunctions of literals)"
    )


def _literals(node: Sexp, source: str) -> list[Term]:
    """A conjunction of (negated) atoms, or one."""
    head = _head(node)
    if not isinstance(node, list):
        raise _unsupported(node, source, f"{_word(node, source, 'a formula')!r}")
    if not node:
        return []
    if head == "and":
        return [t for part in node[1:] for t in _literals(part, source)]
    if head == "not":
        if len(node) != 2 or _head(node[1]) in ("and", "or", "not", None):
            raise _unsupported(node, source, "a negation of anything but an atom")
        (term,) = _literals(node[1], source)
        return [Term(term.predicate, term.args, False)]
    if head in ("or", "imply", "exists", "forall", "when", "=", "increase", "decrease", None):
        raise _unsupported(node, source, f"{head or 'a nested list'!r}")
    args = tuple(_word(a, source, "a name or variable") for a in node[1:])
    return [Term(head, args, True)]


def _header(tree: list[Sexp], kind: str, source: str) -> str:
    """The NAME of ``(define (KIND NAME) ...)``, or "" when the header has no one name."""
    header = tree[1] if len(tree) >= 2 else None
    if _head(tree) != "define" or not isinstance(header, list) or _head(header) != kind:
        raise PddlError(f"{_where(tree, source)}: expected (define ({kind} NAME) ...)")
    return _word(header[1], source, f"the {kind}'s name") if len(header) == 2 else ""


def read_domain(text: str, source: str) -> Domain:
    """The domain in ``text`` (``source`` names it in errors)."""
    tree = _sexp(text, source)
    name = _header(tree, "domain", source)
    supertype: dict[str, str] = {}
    constants: dict[str, str] = {}
    predicates: dict[str, tuple[str, ...]] = {}
    actions: dict[str, Schema] = {}
    for section in tree[2:]:
        head = _head(section)
        if not isinstance(section, list) or head is None:  # a word, or a list of lists
            raise _unsupported(section, source, f"section {head!r}")
        if head == ":requirements":
            for req in section[1:]:
                if (word := _word(req, source, "a requirement")) not in REQUIREMENTS:
                    raise _unsupported(req, source, f"requirement {word!r}")
        elif head == ":types":
            supertype.update(_typed(section[1:], source, "a type"))
        elif head == ":constants":
            constants.update(_typed(section[1:], source, "a constant"))
        elif head == ":predicates":
            for decl in section[1:]:
                if not isinstance(decl, list) or not decl:
                    raise PddlError(f"{_where(decl, source)}: expected (PREDICATE ?var ...)")
                pred = _word(decl[0], source, "a predicate's name")
                args = _typed(decl[1:], source, "a variable")
                predicates[pred] = tuple(kind for _var, kind in args)
        elif head == ":action":
            schema = _schema(section, source)
            if schema.name in actions:
                raise PddlError(f"{_where(section, source)}: action {schema.name!r} twice")
            actions[schema.name] = schema
        else:
            raise _unsupported(section, source, f"section {head!r}")
    domain = Domain(name, supertype, constants, predicates, actions)
    for schema in actions.values():
        variables = {v for v, _ in schema.parameters}
        for term in (*schema.pre, *schema.effects):
            _check_term(domain, term, variables, constants, f"{source}: action {schema.name!r}")
    return domain


def _schema(section: list[Sexp], source: str) -> Schema:
    name = _word(section[1], source, "the action's name") if len(section) > 1 else ""
    fields: dict[str, Sexp] = {}
    rest = section[2:]
    for key, value in zip(rest[::2], rest[1::2], strict=False):
        fields[_word(key, source, "':parameters', ':precondition' or ':effect'")] = value
    unknown = set(fields) - {":parameters", ":precondition", ":effect"}
    if unknown or len(rest) % 2:
        raise _unsupported(section, source, f"action {name!r}'s fields {sorted(unknown)}")
    params = fields.get(":parameters", [])
    if not isinstance(params, list):
        raise PddlError(f"{_where(params, source)}: expected a parameter list")
    parameters = tuple(_typed(params, source, "a variable"))
    pre = tuple(_literals(fields.get(":precondition", []), source))
    effects = tuple(_literals(fields.get(":effect", []), source))
    return Schema(name, parameters, pre, effects)


def _check_term(
    domain: Domain, term: Term, variables: set[str], names: Iterable[str], where: str
) -> None:
    arity = domain.predicates.get(term.predicate)
    if arity is None:
        raise PddlError(f"{where}: undefined predicate {term.predicate!r}")
    if len(arity) != len(term.args):
        raise PddlError(
            f"{where}: {term.predicate!r} takes {len(arity)} arguments, given {len(term.args)}"
        )
    known = set(names)
    for arg in term.args:
        if arg.startswith("?") and arg not in variables:
            raise PddlError(f"{where}: undefined variable {arg!r}")
        if not arg.startswith("?") and arg not in known:
            raise PddlError(f"{where}: undefined object {arg!r}")


def read_problem(domain: Domain, text: str, source: str) -> Task:
    """The problem in ``text`` over ``domain``."""
    tree = _sexp(text, source)
    name = _header(tree, "problem", source)
    objects: dict[str, str] = {}
    init: list[Term] = []
    goal: list[Term] = []
    for section in tree[2:]:
        head = _head(section)
        if not isinstance(section, list) or head is None:  # a word, or a list of lists
            raise _unsupported(section, source, f"section {head!r}")
        if head == ":domain":
            named = _word(section[1], source, "a domain name") if len(section) == 2 else ""
            if named != domain.name:
                raise PddlError(f"{_where(section, source)}: domain {named!r}, not {domain.name!r}")
        elif head == ":objects":
            objects.update(_typed(section[1:], source, "an object"))
        elif head == ":init":
            for atom in section[1:]:
                init += _literals(atom, source)
        elif head == ":goal" and len(section) == 2:
            goal = _literals(section[1], source)
        else:
            raise _unsupported(section, source, f"section {head!r}")
    everything = {**objects, **{c: t for c, t in domain.constants.items() if c not in objects}}
    for term in (*init, *goal):
        _check_term(domain, term, set(), everything, f"{source}: {term.predicate!r}")
    if any(not t.positive for t in init):
        raise _unsupported(tree, source, "a negative initial atom")
    return Task(
        domain,
        name,
        everything,
        frozenset((t.predicate, t.args) for t in init),
        tuple((t.predicate, t.args, t.positive) for t in goal),
    )


# --- grounding and replay -------------------------------------------------------------------


def atom_text(predicate: str, args: tuple[str, ...], rename=lambda name: name) -> str:
    """``at(a, start)``, or ``handempty`` for an atom without arguments."""
    return f"{predicate}({', '.join(rename(a) for a in args)})" if args else predicate


def all_atoms(task: Task) -> Iterator[tuple[str, tuple[str, ...]]]:
    """Every predicate over the objects of its argument types."""
    for predicate, kinds in task.domain.predicates.items():
        for args in itertools.product(*(task.of_type(k) for k in kinds)):
            yield predicate, args


def instantiate(task: Task, schema: Schema, args: tuple[str, ...]) -> Ground | None:
    """``schema`` applied to ``args``, simplified as unified-planning's grounder does (module
    docstring); None when that leaves no action."""
    binding = dict(zip((v for v, _ in schema.parameters), args, strict=True))
    static = task.domain.static
    pre: dict[tuple[str, tuple[str, ...]], bool] = {}
    for term in schema.pre:
        atom = term.ground(binding)
        if term.predicate in static:
            if (atom in task.init) != term.positive:
                return None
            continue
        if pre.get(atom, term.positive) != term.positive:
            return None  # p and not p
        pre[atom] = term.positive
    effects: dict[tuple[str, tuple[str, ...]], bool] = {}
    for term in schema.effects:
        atom = term.ground(binding)
        if effects.get(atom, term.positive) != term.positive:
            return None  # adds and deletes one atom
        effects[atom] = term.positive
    return Ground(schema.name, args, tuple(pre.items()), tuple(effects.items()))


def ground_all(task: Task) -> Iterator[Ground]:
    """Every ground action of ``task``, schema by schema, arguments in the objects' order."""
    for schema in task.domain.actions.values():
        kinds = [kind for _var, kind in schema.parameters]
        for args in itertools.product(*(task.of_type(k) for k in kinds)):
            action = instantiate(task, schema, args)
            if action is not None:
                yield action


def applicable(schema: Schema, args: tuple[str, ...], state: frozenset) -> bool:
    """Whether the lifted ``schema`` on ``args`` may run in ``state`` (a set of true atoms, the
    static ones included): every precondition literal holds there."""
    binding = dict(zip((v for v, _ in schema.parameters), args, strict=True))
    return all((t.ground(binding) in state) == t.positive for t in schema.pre)


def apply(schema: Schema, args: tuple[str, ...], state: frozenset) -> frozenset:
    """The state after the lifted ``schema`` on ``args``: its deletions, then its additions.
    (No action of the domain adds and deletes one atom: :func:`instantiate` has none.)"""
    binding = dict(zip((v for v, _ in schema.parameters), args, strict=True))
    deleted = {t.ground(binding) for t in schema.effects if not t.positive}
    added = {t.ground(binding) for t in schema.effects if t.positive}
    return frozenset((state - deleted) | added)


def holds(task: Task, state: frozenset) -> bool:
    """Whether ``state`` satisfies the goal."""
    return all(((p, args) in state) == positive for p, args, positive in task.goal)


def load_domain(path: Path) -> Domain:
    return read_domain(path.read_text(), str(path))
