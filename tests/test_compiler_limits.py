"""The compiler's limits (docs/language.md, "Limits"): no input of any size ends in a Python
exception other than CompileErrors, each error at the expression that passes a limit; what the
VM's verifier would refuse is refused at compile time, at its place; and what compiles verifies.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest
from test_errors import assert_clean_failure, compile_text

import protoswarm
from protoswarm.compiler import CompileErrors, compile_source, simplify
from protoswarm.compiler.asm import MAX_OPEN_JUMPS
from protoswarm.compiler.limits import MAX_DEPTH, MAX_NODES
from protoswarm.native import Program

ROOT = Path(__file__).resolve().parent.parent


def errors(src: str) -> list[str]:
    """The error lines of compiling src (which must fail), as psc prints them."""
    with pytest.raises(CompileErrors) as e:
        compile_source(src, "p.proto")
    return [ln for ln in e.value.format().splitlines() if ": error: " in ln]


def value(src: str, robots: int = 2):
    """Robot 0's output after two rounds on a line of robots 1 m apart."""
    swarm = protoswarm.Swarm(protoswarm.compile(src), [(float(i), 0.0) for i in range(robots)], comm_range=1.5)
    swarm.run(2)
    return swarm.value(0)


def nest(open_: str, leaf: str, close: str, n: int) -> str:
    return open_ * n + leaf + close * n


# forms nested 100,000 deep: each is refused at the '(' that passes MAX_DEPTH, before anything recurses
DEEP = {
    "+": ("(+ 1 ", "1", ")"), "tup": ("(tup ", "1", ")"), "let": ("(let ((x 1)) ", "x", ")"),
    "if": ("(if (id) 2 ", "1", ")"), "fun": ("((fun (x) ", "x", ") 1)"), "rep": ("(rep x 0 ", "x", ")"),
    "hood": ("(min-hood (+ (nbr-range) ", "1", "))"), "parentheses": ("(", "", ")"),
}


@pytest.mark.parametrize("form", sorted(DEEP))
def test_nesting_of_any_depth_is_an_error_at_the_paren_that_passes_the_limit(form: str) -> None:
    open_, leaf, close = DEEP[form]
    src = nest(open_, leaf, close, 100_000)
    (head,) = errors(src)
    depth, col = 0, 0
    while depth <= MAX_DEPTH:  # the column of the first '(' at depth 1001
        depth += {"(": 1, ")": -1}.get(src[col], 0)
        col += 1
    assert head == f"p.proto:1:{col}: error: expressions nest more than {MAX_DEPTH} levels deep here " \
                   "(the compiler's limit)"


def test_psc_reports_deep_nesting_in_one_line_and_exit_1(tmp_path: Path) -> None:
    r = compile_text(tmp_path, nest("(+ 1 ", "1", ")", 100_000))
    assert_clean_failure(r)
    assert r.stderr.splitlines()[0].startswith("prog.proto:1:5001: error: expressions nest more than 1000")
    assert max(len(ln) for ln in r.stderr.splitlines()) < 200  # the excerpt is a window, not 500 kB
    assert not (tmp_path / "out.psb").exists()


# just under the limit, every pass recurses almost MAX_DEPTH deep: the room it has suffices
NEAR = {"+": ("(+ 1 ", "1", ")", MAX_DEPTH - 1, 999 + 1), "neg": ("(neg ", "1", ")", MAX_DEPTH - 1, -1.0),
        "mux": ("(mux (id) 1 ", "2", ")", MAX_DEPTH - 1, 2.0), "if": ("(if (id) 1 ", "2", ")", MAX_DEPTH - 1, 2.0),
        "sqrt": ("(sqrt ", "1", ")", MAX_DEPTH - 1, 1.0), "1st": ("(1st (tup ", "3", "))", MAX_DEPTH // 2 - 1, 3.0)}


@pytest.mark.parametrize("form", sorted(NEAR))
def test_nesting_just_under_the_limit_compiles_and_runs(form: str) -> None:
    open_, leaf, close, n, want = NEAR[form]
    assert value(nest(open_, leaf, close, n)) == want


N, n = 100_000, 5_000  # every kind past the limit; the call and the sum with 100,000 arguments
ARGS = {"+": "(+ " + "(id) " * N + ")", "max": "(max " + "(id) " * n + ")", "and": "(and " + "(id) " * n + ")",
        "def": "(def f (" + " ".join(f"a{i}" for i in range(N)) + ") a0)\n(f " + "1 " * N + ")",
        "let": "(let (" + " ".join(f"(x{i} (id))" for i in range(n)) + ") x0)",
        "let*": "(let* (" + " ".join(f"(x{i} (id))" for i in range(n)) + ") x0)",
        "fold": "(fold + 0 (tup " + "(id) " * n + "))"}


@pytest.mark.parametrize("form", sorted(ARGS))
def test_many_arguments_are_an_error_at_the_form_not_a_recursion_error(form: str) -> None:
    heads = errors(ARGS[form])
    assert len(heads) == 1 and re.match(r"p\.proto:\d+:\d+: error: (this expression nests more than 1000 levels "
                                        r"deep once calls are inlined|this value is too large for the VM)", heads[0])


def test_a_thousand_arguments_compile() -> None:
    assert value("(+ " + "(id) " * 999 + ")") == 0.0
    assert value("(fold + 0 (tup " + "(id) " * 250 + "))") == 0.0


def test_100000_flat_values_are_an_error_at_the_value() -> None:
    (head,) = errors("(tup " + "1 " * 100_000 + ")")
    assert head.startswith("p.proto:1:1: error: this value is too large for the VM: its shape has 100001 parts")


def test_a_long_def_chain_compiles_and_calls_nest_at_most_64_deep() -> None:
    chain = "".join(f"(def f{i} (x) (f{i - 1} x))\n" if i else "(def f0 (x) x)\n" for i in range(10_000))
    assert protoswarm.compile(chain + "(+ 1 2)").bytecode.code  # Tarjan's SCCs without recursion
    (head,) = errors(chain + "(f9999 1)")
    assert "error: calls nest more than 64 deep while inlining (f" in head


def test_long_cycles_of_recursive_defs_compile() -> None:
    n = 250  # their cycle's path was computed for every member eagerly, in n^3
    defs = "".join(f"(def f{i} (x) (if (< x 0) x (f{(i + 1) % n} (- x 1))))\n" for i in range(n))
    assert value(defs + "(f0 3)") == -1.0


def test_exponential_inlining_stops_at_the_size_limit() -> None:
    src = "(def f0 (x) (+ x 1))\n" + "".join(f"(def f{i} (x) (+ (f{i - 1} x) (f{i - 1} (id))))\n"
                                             for i in range(1, 40)) + "(f39 1)"
    heads = errors(src)
    assert len(heads) == 1 and f"the program grows to more than {MAX_NODES} expressions here" in heads[0]


def test_exponential_shapes_stop_at_the_size_limit() -> None:
    src = "(let* ((t0 (tup 1 2)) " + " ".join(f"(t{i} (tup t{i - 1} t{i - 1}))" for i in range(1, 60)) + ") t59)"
    (head,) = errors(src)
    assert "this value is too large for the VM: its shape has 131071 parts" in head


def test_simplify_rewrites_each_node_once(monkeypatch: pytest.MonkeyPatch) -> None:
    """A let kept had its value rewritten twice: 2^n work for n nested lets (nested vdot hung)."""
    calls = []
    rewrite = simplify._rewrite

    def counted(*a):
        calls.append(1)
        return rewrite(*a)

    monkeypatch.setattr(simplify, "_rewrite", counted)
    assert protoswarm.compile(nest("(vdot (tup 1 2) (tup ", "1 2", "))", 40)).bytecode.code
    assert len(calls) < 20_000  # about 8,000 nodes; 2^40 before


# ---- what the verifier refuses, refused at compile time ------------------------------------

def test_the_open_jump_limit_is_the_verifiers() -> None:
    config = (ROOT / "vm" / "ps_config.h").read_text()
    assert f"#define PS_VERIFY_MAX_PENDING {MAX_OPEN_JUMPS}" in config


def test_too_many_open_branches_is_an_error_at_the_branch() -> None:
    (head,) = errors(nest("(if (id) ", "1", " 2)", 70))
    assert head.startswith("p.proto:1:577: error: more than 64 branches are open at once here")
    assert value(nest("(if (id) ", "1", " 2)", 60)) == 2.0  # fewer verify and run


def test_nested_rep_inits_past_the_open_jump_limit() -> None:
    (head,) = errors(nest("(rep x ", "0", " x)", 70))
    assert "more than 64 branches are open at once here" in head


@pytest.mark.parametrize(("src", "text"), [
    ("(all " + " ".join(f"(probe p{i} (tup))" for i in range(300)) + " 1)", "more than 256 probes"),
    ("(tup " + " ".join(f"'s{i}" for i in range(400)) + ")", "more than 256 distinct constants"),
    ("(tup " + " ".join(f"{i}.5" for i in range(300)) + ")", "more than 256 distinct constants"),
    ("(all " + "(if (id) (min-hood (nbr 1)) 2) " * 300 + ")", "more than 256 branches of if or loop hold"),
    ("".join(f"(def r{i} (n) (if (< n 1) 0 (r{i} (- n 1))))\n" for i in range(300))
     + "(+ " + " ".join(f"(r{i} 1)" for i in range(300)) + ")", "more than 256 recursive functions"),
])
def test_vm_limits_are_compile_errors_with_a_place(src: str, text: str) -> None:
    heads = errors(src)
    assert heads and all(re.match(r"p\.proto:\d+:\d+: error: ", h) for h in heads), heads
    assert any(text in h for h in heads), heads


def test_values_of_no_scalars_verify_and_run() -> None:
    """A fold over empty tuples and a rep of one made code the verifier refuses (FOLDN 0) or a KeyError."""
    assert value("(min-hood (nbr (tup)))") == []
    assert value("(once (tup))") == []
    assert value("(tup (min-hood (nbr (tup 1 (id))) (fun (v) (tup))))") == [[1.0, 1.0]]


def test_a_function_as_the_value_of_a_let_is_an_error() -> None:
    (head,) = errors("(let ((x 1)) +)")
    assert head == "p.proto:1:14: error: '+' is a function, not a value"


def test_what_compiles_verifies() -> None:
    for src in ("(tup" + " (id)" * 255 + ")", nest("(if (id) 2 ", "1", ")", 300), "(+ " + "(id) " * 999 + ")"):
        Program(protoswarm.compile(src).to_bytes())  # raises LoadError if the VM refuses it


def test_max_depth_is_checked_by_the_api() -> None:
    for bad in (-1, 65536, 10**400):
        with pytest.raises(ValueError, match="max_depth must be an integer from 0 to 65535"):
            compile_source("1", max_depth=bad)


def test_the_recursion_limit_is_put_back_after_compiling_in_threads() -> None:
    import sys
    import threading

    before = sys.getrecursionlimit()
    threads = [threading.Thread(target=compile_source, args=(nest("(+ 1 ", "1", ")", 990),)) for _ in range(3)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert sys.getrecursionlimit() == before
