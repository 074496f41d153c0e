# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""docs/results.md's tables are written by ``report --results`` between their markers."""

from pathlib import Path

from hexapod_compliance.experiments import results
import pytest

DOCUMENT = """# Results

Prose before, with a | bar and a \\1 that must stay as they are.

<!-- report: hexapod -->
| old | table |
|---|---|
<!-- /report: hexapod -->

Prose between.

<!-- report: insertion -->
<!-- /report: insertion -->
"""


def test_a_table_goes_between_its_markers_and_the_prose_stays():
    text = results.replace_tables(DOCUMENT, {'hexapod': '| new | \\1 |\n|---|---|\n'})
    assert '| old |' not in text and '| new | \\1 |\n|---|---|\n<!-- /report: hexapod -->' in text
    assert text.replace('| new | \\1 |\n|---|---|\n', '| old | table |\n|---|---|\n') == DOCUMENT
    assert results.replace_tables(text, {'insertion': 'x'}).count('x\n<!-- /report: insertion')
    with pytest.raises(ValueError, match='report: obstacle'):
        results.replace_tables(DOCUMENT, {'obstacle': ''})


def test_write_results_checks_every_block_before_it_runs_anything(tmp_path, monkeypatch):
    ran = []

    def table(name):
        def run(seed, progress):
            ran.append((name, seed))
            return f'| {name} |\n|---|'
        return run
    monkeypatch.setattr(results, 'TABLES', {name: table(name) for name in results.TABLES})
    path = tmp_path / 'results.md'
    path.write_text(DOCUMENT)
    with pytest.raises(ValueError, match='obstacle'):
        results.write_results(path, ('hexapod', 'obstacle'))
    assert ran == [] and path.read_text() == DOCUMENT
    assert results.write_results(path, ('hexapod', 'insertion'), seed=3, command='cmd') == \
        ['hexapod', 'insertion']
    written = path.read_text()
    assert ran == [('hexapod', 3), ('insertion', 3)]
    assert 'Written by `cmd` on ' in written and '(lockstep, seed 3).\n\n| hexapod |' in written
    assert written.startswith(DOCUMENT.split('<!--')[0]) and 'Prose between.' in written


def test_the_results_document_has_a_block_for_every_table():
    text = (Path(__file__).parents[1] / 'docs' / 'results.md').read_text(encoding='utf-8')
    for name in results.TABLES:
        assert results.block(name).search(text), f'docs/results.md has no {name} block'
    assert results.HEXAPOD_SCENARIOS == ('hexapod_flat', 'hexapod_soft', 'hexapod_sand',
                                         'hexapod_obstacle', 'hexapod_mixed')
