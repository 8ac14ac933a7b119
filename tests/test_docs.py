"""The README's scenario table is the one the schema's comments make."""

from pathlib import Path

from mmdrake.sim import docs

README = Path(__file__).resolve().parents[1] / "README.md"


def test_readme_table_matches_the_schema():
    """Regenerate with: python -c "from pathlib import Path; from mmdrake.sim import
    docs; p = Path('README.md'); p.write_text(docs.with_table(p.read_text()))"."""
    assert docs.readme_table(README.read_text()) == docs.table()


def test_every_schema_field_has_a_comment():
    for path, _, unit, meaning in docs.rows():
        assert meaning or unit, path


def test_the_controller_has_at_most_thirty_fields_a_user_tunes():
    """method, controller.* (the damping's seven functions counted once each),
    extensions.*, pilot.* (issue 17: cut the knobs that do nothing)."""
    rows = [p for p, *_ in docs.rows()
            if p == "method" or p.startswith(("controller.", "extensions.", "pilot."))]
    tuned = [p for p in rows if ".<rate>." not in p and p != "controller.damping"]
    assert len(tuned) <= 30, tuned
