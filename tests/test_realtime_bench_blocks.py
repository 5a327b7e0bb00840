"""The bench writes its generated blocks into BENCHMARKS.md between their own markers: the
``bench:`` block (make bench) and the ``soak:`` block (--sections soak) replace only
themselves, and the hand-written text around them stays."""
from finger_bringup.bench import BEGIN, END, SOAK_BEGIN, SOAK_END, write_markdown


def test_bench_and_soak_blocks_replace_only_themselves(tmp_path):
    md = tmp_path / 'BENCHMARKS.md'
    md.write_text(f'# Benchmarks\n\nintro\n\n{BEGIN}\nold bench\n{END}\n\n## Where the time goes\n\nnotes\n')
    write_markdown(str(md), 'soak 1', SOAK_BEGIN, SOAK_END)
    text = md.read_text()
    assert text.index(END) < text.index('## Soak (issue 8)') < text.index(SOAK_BEGIN) < text.index('## Where')
    assert 'old bench' in text and f'{SOAK_BEGIN}\nsoak 1\n{SOAK_END}' in text
    write_markdown(str(md), 'new bench')
    text = md.read_text()
    assert 'old bench' not in text and f'{BEGIN}\nnew bench\n{END}' in text and 'soak 1' in text
    write_markdown(str(md), 'soak 2', SOAK_BEGIN, SOAK_END)
    text = md.read_text()
    assert 'soak 1' not in text and 'soak 2' in text and 'new bench' in text
    assert text.count('## Soak (issue 8)') == 1 and text.count(SOAK_BEGIN) == 1
    assert text.startswith('# Benchmarks\n\nintro\n\n') and text.endswith('## Where the time goes\n\nnotes\n')
