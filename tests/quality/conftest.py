"""The quality tier's summary: which cross-check caught which mutant, and on what."""
from __future__ import annotations


def pytest_terminal_summary(terminalreporter) -> None:
    """One line per caught mutant, from the properties test_mutant_is_caught records."""
    rows = []
    for rep in terminalreporter.stats.get("passed", []):
        props = dict(getattr(rep, "user_properties", ()))
        if "mutant" in props and rep.when == "call":
            rows.append(props)
    if not rows:
        return
    terminalreporter.section("mutants caught")
    width = max(len(p["mutant"]) for p in rows)
    for p in rows:
        terminalreporter.write_line(f"{p['mutant']:<{width}}  {p['caught_by']:<19} {p['patches']}")
        terminalreporter.write_line(f"{'':<{width}}  on {p['input'][:110]}")
        terminalreporter.write_line(f"{'':<{width}}  {p['evidence'][:160]}")
