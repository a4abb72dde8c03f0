"""Properties of the compiler over generated programs (hypothesis), as docs/reliability.md promises:

- any text either compiles or gets CompileErrors, every one at a `file:line:col` of the user's
  file (none in <library>, none without a place), never another exception;
- every compiled program passes the VM's own verifier (the C loader, through protoswarm.native);
- compile -> disassemble -> assemble gives the same code, and the container reads back to the
  same bytes;
- the .psb reader and the disassembler, given any bytes, raise BytecodeError or succeed.

Programs are drawn from the language's forms and primitives (compiler/prims.py, docs/language.md),
mostly well formed so that many compile, with noise (unknown names, wrong arities, bad literals)
mixed in. Runs are bounded and deterministic: derandomize, no example database, no deadline.
"""

from __future__ import annotations

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from protoswarm.compiler import CompileErrors, compile_source, prims
from protoswarm.compiler.asm import assemble, read_listing
from protoswarm.compiler.bytecode import Bytecode, BytecodeError
from protoswarm.compiler.disasm import listing
from protoswarm.native import Program

FILE = "gen.proto"
BOUNDED = settings(max_examples=300, deadline=None, derandomize=True, database=None,
                   suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])

UNARY = [n for n in prims.names() if prims.info(n).kind == "pointwise1"]
BINARY = [n for n in prims.names() if prims.info(n).kind in ("pointwise2", "compare")]
VARIADIC = [n for n in prims.names() if prims.info(n).kind in ("arith", "minmax", "logic")]
SENSORS = prims.SENSORS.split()
HOODS = ["min-hood", "max-hood", "sum-hood", "int-hood", "any-hood", "all-hood", "min-hood+"]
LIBRARY = ["distance-to", "dilate", "gradcast", "elect-leader", "time", "brownian", "cluster", "disperse",
           "grad", "disperse-from", "cluster-to", "contour-field", "is-light", "cover-light", "vdot", "vlen",
           "normalize", "rotate", "polar-to-rect", "rect-to-polar"]
VARS = ["x", "y", "z", "r", "f", "g"]
NOISE = ["#q", "2..3", "1e39", "-1e39", "1e-50", "340282356779733661637539395458142568448", "nan", "'", "#t", "#f",
         "()", "(tup)", "(nul-tup)", "inf", "pi", "e", "(def h (a) a)", "elt", "+", "nbr", "fold",
         "(def h ((a 1) b) b)", "(h 1)"]

numbers = st.one_of(st.integers(-200, 200).map(str),
                    st.floats(allow_nan=False, allow_infinity=False, width=32).map(repr),
                    st.sampled_from(["0.5", "1e3", "-2.5", ".5", "3.4028235e38", "1e-45"]))
sensors = st.sampled_from([f"({s})" for s in SENSORS])
atoms = st.one_of(numbers, sensors, st.sampled_from(["x", "y"]), numbers, sensors, st.sampled_from(VARS),
                  st.sampled_from([f"'{s}" for s in ("a", "b", "red")]),
                  st.sampled_from(["(nbr-range)", "(nbr-vec)", "(nbr-lag)", "(nbr-heading)"]), numbers, sensors,
                  st.sampled_from(NOISE))


def form(head: str, *parts: st.SearchStrategy[str]) -> st.SearchStrategy[str]:
    return st.tuples(*parts).map(lambda xs: "(" + " ".join([head, *xs]) + ")")


def forms(e: st.SearchStrategy[str]) -> st.SearchStrategy[str]:
    """One level of the language's forms over sub-expressions e."""
    some = st.lists(e, min_size=0, max_size=4).map(" ".join)
    return st.one_of(
        st.tuples(st.sampled_from(VARIADIC), some).map(lambda t: f"({t[0]} {t[1]})"),
        st.tuples(st.sampled_from(UNARY), e).map(lambda t: f"({t[0]} {t[1]})"),
        st.tuples(st.sampled_from(BINARY), e, e).map(lambda t: f"({t[0]} {t[1]} {t[2]})"),
        some.map(lambda s: f"(tup {s})"),
        form("if", e, e, e), form("mux", e, e, e),
        st.tuples(st.sampled_from(VARS[:3]), e, e).map(lambda t: f"(let (({t[0]} {t[1]})) {t[2]})"),
        st.tuples(e, e, e).map(lambda t: f"(let* ((x {t[0]}) (y {t[1]})) {t[2]})"),
        st.tuples(e, e).map(lambda t: f"(rep r {t[0]} {t[1]})"),
        st.tuples(e, e, e).map(lambda t: f"(rep (tup x y) (tup {t[0]} {t[1]}) {t[2]})"),
        form("once", e),
        st.tuples(st.sampled_from(HOODS), e).map(lambda t: f"({t[0]} (nbr {t[1]}))"),
        st.tuples(st.sampled_from(HOODS), e).map(lambda t: f"({t[0]} (+ (nbr {t[1]}) (nbr-range)))"),
        st.tuples(e, e).map(lambda t: f"(min-hood (nbr (tup {t[0]} {t[1]})) 1st)"),
        form("nbr", e),
        st.tuples(e, st.integers(-1, 3)).map(lambda t: f"(elt {t[0]} {t[1]})"),
        st.tuples(e, e).map(lambda t: f"(elt {t[0]} {t[1]})"),
        st.tuples(st.sampled_from(["1st", "2nd", "3rd", "len"]), e).map(lambda t: f"({t[0]} {t[1]})"),
        st.tuples(st.sampled_from(["+", "*", "max", "(fun (a b) (+ a b))"]), e, e).map(
            lambda t: f"(fold {t[0]} {t[1]} {t[2]})"),
        form("find", e, e), form("assoc", e, e), form("rnd", e, e),
        st.tuples(e, e).map(lambda t: f"((fun (x) {t[0]}) {t[1]})"),
        st.tuples(e, e).map(lambda t: f"((fun (x (y 1)) {t[0]}) {t[1]})"),
        st.tuples(e).map(lambda t: f"(let ((f (fun (x) {t[0]}))) (f (f 1)))"),
        st.tuples(st.sampled_from(LIBRARY), some).map(lambda t: f"({t[0]} {t[1]})"),
        form("while", e, e), form("wait", e),
        st.lists(e, min_size=1, max_size=3).map(lambda xs: "(loop " + " ".join(f"(while (wait 1) {x})" for x in xs)
                                                + ")"),
        st.tuples(st.sampled_from(["p", "q"]), e).map(lambda t: f"(probe {t[0]} {t[1]})"),
        st.tuples(st.sampled_from(["mov", "rgb", "red"]), e).map(lambda t: f"({t[0]} {t[1]})"),
        st.lists(e, min_size=1, max_size=3).map(lambda xs: "(all " + " ".join(xs) + ")"),
        st.lists(e, min_size=0, max_size=3).map(lambda xs: "(" + " ".join(xs) + ")"),  # noise: any list
    )


# deferred, not st.recursive: recursive's nested strategies have a repr that grows exponentially
expressions: st.SearchStrategy[str] = st.deferred(lambda: st.one_of(atoms, atoms, forms(expressions)))
# definitions before the expression, and the function (if any) the expression is passed to
DEFS = [("", ""), ("", ""), ("(def f (x) (+ x 1))\n", "f"), ("(def g (x (y 2)) (* x y))\n", "g"),
        ("(def fact (n) (if (<= n 1) 1 (* n (fact (- n 1)))))\n", "fact"),
        ("(def ev (n) (if (<= n 0) 1 (od (- n 1))))\n(def od (n) (if (<= n 0) 0 (ev (- n 1))))\n", "ev"),
        ("(def distance-to (s) (mux s 0 1))\n", ""), ("(def vlen (a b) a)\n", "")]
SCOPES = ["{}", "(let ((x (id)) (y (light))) {})", "(let ((x (tup 1 (id))) (y 2)) {})"]  # x and y bound, or not
programs = st.tuples(st.sampled_from(DEFS), st.sampled_from(SCOPES), expressions).map(
    lambda t: t[0][0] + t[1].format(f"({t[0][1]} {t[2]})" if t[0][1] else t[2]))


def check(src: str) -> None:
    """The three properties for one program text."""
    try:
        compiled = compile_source(src, FILE)
    except CompileErrors as e:
        assert e.errors
        for err in e.errors:
            assert err.span is not None and err.span.file == FILE, (src, str(err))
        heads = [ln for ln in e.format().splitlines() if ": error: " in ln]
        assert heads and all(ln.startswith(f"{FILE}:") for ln in heads), e.format()
        return
    data = compiled.to_bytes()
    for blob in (data, compiled.to_bytes(strip=True)):
        Program(blob)  # the C verifier: raises LoadError (a BytecodeError) on refusal
    bc = Bytecode.from_bytes(data)
    assert bc.to_bytes() == data
    text = listing(bc)
    code, _ = assemble(read_listing(text))
    assert code == bc.code, (src, text)


@BOUNDED
@given(programs)
def test_generated_programs_compile_or_fail_at_a_place_and_verify_and_round_trip(src: str) -> None:
    check(src)


SOURCE_ALPHABET = st.sampled_from(list("()(() ')\n\t;#|xyz01.e+-9") + ["#|", "|#", "\x00", "\ufeff", "\x07", "\r\n",
                                                                      "\u00a0", "(tup ", "(+ ", "(def ", "(let ((x ",
                                                                      "1e39", "'a", "#t", "(nbr ", "(min-hood "])


@BOUNDED
@given(st.lists(SOURCE_ALPHABET, max_size=40).map("".join))
def test_any_text_compiles_or_fails_at_a_place(src: str) -> None:
    check(src)


def _good_psb() -> list[bytes]:
    srcs = ["(distance-to (= (id) 0))", "(def f (n) (if (< n 1) 1 (* n (f (- n 1))))) (tup 'a (f 3))",
            "(probe p (loop (while (wait 1) (disperse)) (while (wait 2) (brownian))))"]
    return [compile_source(s).to_bytes() for s in srcs]


GOOD = _good_psb()


@st.composite
def mutated_psb(draw: st.DrawFn) -> bytes:
    data = bytearray(draw(st.sampled_from(GOOD)))
    kind = draw(st.sampled_from(["flip", "truncate", "debug", "random"]))
    if kind == "flip":
        for _ in range(draw(st.integers(1, 4))):
            data[draw(st.integers(0, len(data) - 1))] = draw(st.integers(0, 255))
    elif kind == "truncate":
        del data[draw(st.integers(0, len(data))):]
    elif kind == "debug":  # the body kept (its hash holds), the debug section replaced
        body = Bytecode.from_bytes(bytes(data)).stripped().to_bytes()
        section = draw(st.one_of(st.binary(max_size=30), st.sampled_from(
            [b"null", b"[]", b"1", b'"x"', b"[" * 5000 + b"]" * 5000, b'{"lines": 5}', b'{"lines": [[1, 2]]}',
             b'{"lines": [[1e400, 0, 1, 1]]}', b'{"files": [1]}', b'{"output": {"stream": "num"}}',
             b'{"output": ' + b"[" * 100 + b"]" * 100 + b"}", b'{"lines": [[' + b"9" * 5000 + b", 0, 1, 1]]}",
             b'{"symbols": [null]}', b'{"file": []}', b'{"lines": [[0, 7, 1, 1]], "files": ["a"]}'])))
        data = bytearray(body[:3] + bytes([body[3] | 1]) + body[4:] + section)
    else:
        data = bytearray(draw(st.binary(max_size=64)))
    return bytes(data)


@BOUNDED
@given(mutated_psb())
def test_the_reader_and_the_disassembler_take_any_bytes(data: bytes) -> None:
    try:
        bc = Bytecode.from_bytes(data)
    except BytecodeError:
        return
    try:
        Program(data)
    except BytecodeError:
        return
    code, _ = assemble(read_listing(listing(bc)))  # verified code lists and assembles back
    assert code == bc.code
