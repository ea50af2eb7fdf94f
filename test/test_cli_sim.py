# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""escvs-sim (escvs_ros.cli.sim), the result writers and the plots.

The result writers are escvs_ros.analysis.results, the plots escvs_ros.analysis.plotting.

Every CLI run here is a 5 s simulation of a config in config/ (5000 steps at dt = 1 ms).
"""
import json
import time
from pathlib import Path

import numpy as np
import pytest

from escvs_ros.analysis.plotting import decimate, plot_overlay, plot_run
from escvs_ros.analysis.results import (
    flag_divergence,
    read_timeseries_csv,
    to_jsonable,
    write_metrics_json,
    write_timeseries_csv,
)
from escvs_ros.cli.sim import EXIT_CONFIG, EXIT_OK, EXIT_OUTPUT, EXIT_PLANT, main
from escvs_ros.offline.sim import Experiment, simulate

ROOT = Path(__file__).resolve().parents[1]
CONFIGS = {'quadcopter': ROOT / 'config' / 'quad.yaml',
           'satellite': ROOT / 'config' / 'satellite.yaml',
           'unicycle': ROOT / 'config' / 'unicycle.yaml'}
DURATION = 5.0
PNG_MAGIC = b'\x89PNG\r\n\x1a\n'

METRIC_KEYS = {'system', 'duration_s', 'J0', 't_10pct_s', 't_1pct_s', 'J_tail_mean', 'J_tail_max',
               'J_final', 'uhat_peak', 'command_peak', 'final_state', 'completed', 'error', 'diverged',
               'metrics_span_s', 'failed_at_s'}


def _run(capsys, *argv):
    """main(argv) -> (exit code, stdout, stderr)."""
    code = main([str(a) for a in argv])
    out = capsys.readouterr()
    return code, out.out, out.err


def _png_ok(path: Path) -> bool:
    data = path.read_bytes()
    return data[:8] == PNG_MAGIC and b'IEND' in data[-16:]


@pytest.fixture(scope='module')
def cli_runs(tmp_path_factory):
    """One escvs-sim run per system: {system: (exit code, out dir, stdout)}."""
    runs = {}
    for system, cfg in CONFIGS.items():
        out = tmp_path_factory.mktemp(system)
        code = main([str(cfg), '--duration', str(DURATION), '--out', str(out)])
        runs[system] = (code, out)
    return runs


@pytest.mark.parametrize('system', sorted(CONFIGS))
def test_outputs_exist_and_metrics_keys(cli_runs, system):
    code, out = cli_runs[system]
    assert code == EXIT_OK
    m = json.loads((out / 'metrics.json').read_text())
    assert METRIC_KEYS <= set(m), METRIC_KEYS - set(m)
    assert m['system'] == system
    assert m['duration_s'] == DURATION and m['metrics_span_s'] == [0.0, DURATION]
    assert m['completed'] is True and m['error'] is None and m['failed_at_s'] is None
    assert isinstance(m['diverged'], bool)
    exp = Experiment.from_files(CONFIGS[system])
    published = [a for a in exp.controller.axes if a != 'none']
    assert set(m['command_peak']) == set(published)
    assert set(m['final_state']) == set(exp.plant_cls.STATE_NAMES)
    assert m['samples'] == round(DURATION / exp.dt_s)


@pytest.mark.parametrize('system', sorted(CONFIGS))
def test_csv_columns_and_rows(cli_runs, system):
    _, out = cli_runs[system]
    cols = read_timeseries_csv(out / 'timeseries.csv')
    exp = Experiment.from_files(CONFIGS[system])
    for name in ('t', 'J', 'J_measured', 'uhat', 'h', *exp.plant_cls.STATE_NAMES):
        assert name in cols, name
    for axis in exp.controller.axes:
        if axis != 'none':
            assert f'cmd.{axis}' in cols
    assert any(n.startswith('cmd.') for n in cols)
    n = round(DURATION / exp.dt_s)
    assert all(v.size == n for v in cols.values())
    assert cols['t'][0] == 0.0
    assert np.allclose(np.diff(cols['t']), exp.dt_s)


@pytest.mark.parametrize('system', sorted(CONFIGS))
def test_pngs_valid(cli_runs, system):
    _, out = cli_runs[system]
    pngs = sorted(out.glob('*.png'))
    names = {p.name for p in pngs}
    assert {f'{system}_panels.png', f'{system}_J.png'} <= names
    for p in pngs:
        assert _png_ok(p), p
        assert 20_000 < p.stat().st_size < 5_000_000, (p, p.stat().st_size)


@pytest.mark.parametrize('system', sorted(CONFIGS))
def test_metrics_match_direct_simulation(cli_runs, system):
    _, out = cli_runs[system]
    written = json.loads((out / 'metrics.json').read_text())
    result = simulate(Experiment.from_files(CONFIGS[system], duration_s=DURATION))
    direct = json.loads(json.dumps(to_jsonable(result.metrics())))
    for key, value in direct.items():
        assert written[key] == value, key
    assert written['diverged'] == flag_divergence(result.metrics(), J=result.J)


def test_csv_matches_direct_simulation(cli_runs):
    _, out = cli_runs['quadcopter']
    cols = read_timeseries_csv(out / 'timeseries.csv')
    direct = simulate(Experiment.from_files(CONFIGS['quadcopter'], duration_s=DURATION)).columns()
    assert list(cols) == list(direct)
    for k, v in direct.items():
        np.testing.assert_allclose(cols[k], v, rtol=1e-9, atol=1e-300, err_msg=k)


def test_summary_printed(tmp_path, capsys):
    code, out, err = _run(capsys, CONFIGS['quadcopter'], '--duration', 2, '--no-plots', '--out', tmp_path)
    assert code == EXIT_OK
    for word in ('J0', 't_10pct', 't_1pct', 'J_tail_mean/J0', 'J_final', 'completed: yes', 'diverged: no',
                 'over 0-2 s'):
        assert word in out, word
    assert 'failed' not in out.lower()
    # J_final absolute and relative to J0, as in metrics.json
    m = json.loads((tmp_path / 'metrics.json').read_text())
    assert f"J_final = {m['J_final']:.4e} (J_final/J0 = {m['J_final'] / m['J0']:.3e})" in out
    assert f"J_tail_mean/J0 = {m['J_tail_mean'] / m['J0']:.3e} over 0-2 s" in out
    assert err == ''
    assert not list(tmp_path.glob('*.png'))


def test_help_documents_the_exit_codes(capsys):
    assert main(['--help']) == 0
    out = capsys.readouterr().out
    for code in ('0 done', '2 configuration', '3 the plant stopped', '4 run done but a requested output'):
        assert code in ' '.join(out.split()), code


def test_non_finite_stop_is_reported_as_failed_and_diverged(tmp_path, capsys):
    """The issue's case: the tuned satellite with a 10 ms delay goes non-finite at 43.565 s (the
    step whose quaternion norm overflows; until the kernel refused it, x / inf zeroed the
    quaternion and the failure came one step later, with J = 0 recorded). Its summary said
    J_tail_mean/J0 = 0 and 'diverged: no' (the tail of [160, 200] s had no sample, so the last
    one, J = 0 of the blown-up state, stood for it); J_final is now the last valid sample. The
    config's limits (issue 17, item 4) are switched off by a later file: with them the same run
    fails later, at 108.6 s."""
    out = tmp_path / 'sat'
    unlimited = tmp_path / 'no_limits.yaml'
    unlimited.write_text('escvs_controller:\n  ros__parameters:\n    uhat_limit: .inf\n    command_limit: []\n')
    code, stdout, err = _run(capsys, ROOT / 'config' / 'satellite_tuned.yaml', unlimited, '--delay', 0.01,
                             '--duration', 60, '--no-plots', '--out', out)
    assert code == EXIT_PLANT
    m = json.loads((out / 'metrics.json').read_text())
    assert m['completed'] is False and m['diverged'] is True
    assert m['failed_at_s'] == pytest.approx(43.565, abs=1e-9)
    assert m['J_final'] / m['J0'] > 0.01                            # not the zeroed quaternion's J = 0
    assert m['metrics_span_s'] == [0.0, m['failed_at_s']] and m['duration_s'] == 60.0
    # the tail is the last fifth of the part before the failure, computed here from the record
    cols = read_timeseries_csv(out / 'timeseries.csv')
    tail = cols['J'][cols['t'] >= 0.8 * m['failed_at_s'] - 1e-12]
    assert m['J_tail_mean'] == pytest.approx(float(np.mean(tail)), rel=1e-9)
    assert m['J_tail_mean'] / m['J0'] > 0.1                        # not a zero that reads as success
    assert 'diverged: YES' in stdout and 'completed: NO (FAILED at 43.565 s)' in stdout
    assert 'over 0-43.56 s (failed at 43.56 s)' in stdout
    assert 'last sample before the failure' in stdout
    assert 'plant error' in err and 'non-finite' in err


def test_bad_parameter_exits_2_naming_it(tmp_path, capsys):
    bad = tmp_path / 'bad.yaml'
    text = CONFIGS['quadcopter'].read_text()
    assert 'k: 3.95' in text
    bad.write_text(text.replace('k: 3.95', 'k: -1.0'))
    code, out, err = _run(capsys, bad, '--duration', 1, '--out', tmp_path / 'out')
    assert code == EXIT_CONFIG
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith('escvs-sim: error: ')
    assert "'escvs_controller.k'" in lines[0] and '-1.0' in lines[0]
    assert 'Traceback' not in err
    assert not (tmp_path / 'out' / 'metrics.json').exists()


@pytest.mark.parametrize('argv', [
    ['does_not_exist.yaml'],
    [str(CONFIGS['quadcopter']), '--dt', '-0.001'],
    [str(CONFIGS['quadcopter']), '--duration', '0'],
    [str(CONFIGS['quadcopter']), '--record-every', '0'],
    [str(CONFIGS['quadcopter']), '--noise-std', '-1'],
])
def test_config_errors_exit_2(tmp_path, capsys, argv):
    code, _, err = _run(capsys, *argv, '--out', tmp_path)
    assert code == EXIT_CONFIG
    assert err.strip().startswith('escvs-sim: error: ') and len(err.strip().splitlines()) == 1, err
    assert 'Traceback' not in err


def test_usage_error_exits_2(tmp_path, capsys):
    code, _, err = _run(capsys, CONFIGS['quadcopter'])  # no --out
    assert code == 2
    assert '--out' in err


def test_plant_error_exits_3(tmp_path, capsys):
    cfg = tmp_path / 'spin.yaml'
    text = CONFIGS['quadcopter'].read_text()
    assert 'omega0: [0.0, 0.0, 0.0]' in text
    # a fast pitch rate: theta passes 90 deg within the first second
    cfg.write_text(text.replace('omega0: [0.0, 0.0, 0.0]', 'omega0: [0.0, 20.0, 0.0]'))
    out = tmp_path / 'out'
    code, stdout, err = _run(capsys, cfg, '--duration', 5, '--out', out)
    assert code == EXIT_PLANT
    m = json.loads((out / 'metrics.json').read_text())
    assert m['completed'] is False and m['diverged'] is True
    assert 'singular' in m['error']
    assert 0 < m['failed_at_s'] < 5 and m['metrics_span_s'] == [0.0, m['failed_at_s']]
    assert 'plant error' in err and 'Traceback' not in err
    assert 'completed: NO' in stdout
    cols = read_timeseries_csv(out / 'timeseries.csv')
    assert 0 < cols['t'].size < 5000  # stopped early; what was recorded is kept
    assert all(_png_ok(p) for p in out.glob('*.png')) and list(out.glob('*.png'))


def test_noise_same_seed_identical(tmp_path, capsys):
    def run(tag, seed):
        out = tmp_path / tag
        code, _, _ = _run(capsys, CONFIGS['quadcopter'], '--duration', 5, '--noise-std', 0.01,
                          '--noise-dist', 'gaussian', '--seed', seed, '--no-plots', '--out', out)
        assert code == EXIT_OK
        return json.loads((out / 'metrics.json').read_text()), (out / 'timeseries.csv').read_bytes()

    m1, c1 = run('a', 7)
    m2, c2 = run('b', 7)
    m3, _ = run('c', 8)
    assert m1 == m2 and c1 == c2
    assert m1['experiment']['noise_std'] == 0.01 and m1['experiment']['seed'] == 7
    assert m1['experiment']['noise_distribution'] == 'gaussian'
    assert m3['J_final'] != m1['J_final']  # the seed is used
    cols = read_timeseries_csv(tmp_path / 'a' / 'timeseries.csv')
    assert not np.array_equal(cols['J'], cols['J_measured'])


def test_overrides_reach_the_experiment(tmp_path, capsys):
    out = tmp_path / 'o'
    code, _, _ = _run(capsys, CONFIGS['unicycle'], '--duration', 1, '--dt', 0.002, '--delay', 0.01,
                      '--record-every', 5, '--no-plots', '--out', out)
    assert code == EXIT_OK
    m = json.loads((out / 'metrics.json').read_text())
    assert m['experiment']['dt_s'] == 0.002 and m['experiment']['delay_s'] == 0.01
    assert m['record_every'] == 5 and m['samples'] == 100
    cols = read_timeseries_csv(out / 'timeseries.csv')
    assert cols['t'].size == 100 and np.allclose(np.diff(cols['t']), 0.01)


def test_averaged_flag(tmp_path, capsys):
    out = tmp_path / 'avg'
    code, stdout, err = _run(capsys, CONFIGS['quadcopter'], '--duration', 2, '--averaged', '--out', out)
    assert code == EXIT_OK, err
    assert 'averaged (VOC) prediction' in stdout and err == ''
    avg = read_timeseries_csv(out / 'averaged.csv')
    assert 't' in avg and 'J' in avg and avg['t'].size > 100
    assert _png_ok(out / 'quadcopter_panels.png')


def test_averaged_failure_is_an_error_with_its_cause(tmp_path, capsys, monkeypatch):
    """A simulate_averaged that raises: an error line naming the cause and exit 4 (the run itself
    is written), not 'skipped' with exit 0."""
    import escvs_ros.offline.averaging as averaging

    def broken(exp, t_eval):
        raise RuntimeError('planted failure of the averaged system')

    monkeypatch.setattr(averaging, 'simulate_averaged', broken)
    out = tmp_path / 'avg'
    code, stdout, err = _run(capsys, CONFIGS['quadcopter'], '--duration', 1, '--averaged', '--no-plots',
                             '--out', out)
    assert code == EXIT_OUTPUT
    lines = err.strip().splitlines()
    assert lines == ['escvs-sim: error: --averaged: simulate_averaged failed: RuntimeError: '
                     'planted failure of the averaged system'], err
    assert 'skipped' not in stdout and not (out / 'averaged.csv').exists()
    assert json.loads((out / 'metrics.json').read_text())['completed'] is True


def test_plot_failure_is_an_error_with_its_cause(tmp_path, capsys, monkeypatch):
    import escvs_ros.analysis.plotting as plotting

    def broken(*a, **k):
        raise OSError('planted: disk full')

    monkeypatch.setattr(plotting, 'plot_run', broken)
    out = tmp_path / 'p'
    code, _, err = _run(capsys, CONFIGS['quadcopter'], '--duration', 1, '--out', out)
    assert code == EXIT_OUTPUT
    assert err.strip() == 'escvs-sim: error: plots not written: OSError: planted: disk full', err
    assert (out / 'metrics.json').exists() and not list(out.glob('*.png'))


# ----------------------------------------------------------------------------- io
def test_metrics_json_nonfinite_and_divergence(tmp_path):
    m = {'J0': 1.0, 'J_final': float('inf'), 'J_tail_mean': np.float64('nan'), 'peaks': {'a': np.float32(2.0)},
         'tup': (1, np.int64(2)), 'arr': np.array([1.0, np.nan]), 'flag': np.bool_(True), 'none': None}
    p = write_metrics_json(tmp_path / 'm.json', m)
    text = p.read_text()
    assert 'NaN' not in text and 'Infinity' not in text
    d = json.loads(text)
    assert d['J_final'] is None and d['J_tail_mean'] is None and d['arr'] == [1.0, None]
    assert d['tup'] == [1, 2] and d['flag'] is True and d['peaks'] == {'a': 2.0}
    assert m['diverged'] is True and d['diverged'] is True  # the caller's dict got the flag
    assert list(d) == sorted(d)
    assert text.startswith('{\n  "')


@pytest.mark.parametrize('metrics, J, expected', [
    ({'J0': 1.0, 'J_final': 0.01}, None, False),
    ({'J0': 1.0, 'J_final': 10.0}, None, False),
    ({'J0': 1.0, 'J_final': 10.5}, None, True),
    ({'J0': 1.0, 'J_final': 0.5, 'J_tail_max': float('inf')}, None, True),
    ({'J0': 1.0, 'J_final': 0.5}, np.array([1.0, np.nan, 0.5]), True),
    ({'J0': 1.0, 'J_final': 0.5}, np.array([1.0, 0.7, 0.5]), False),
    ({'J0': None, 'J_final': None}, np.zeros(0), False),
    ({'J0': 1.0, 'J_final': 0.0, 'failed_at_s': 43.6}, np.array([1.0, 0.5, 0.0]), True),  # plant stopped it
    ({'J0': 1.0, 'J_final': 0.0, 'failed_at_s': None}, np.array([1.0, 0.5, 0.0]), False),
])
def test_flag_divergence(metrics, J, expected):
    assert flag_divergence(metrics, J=J) is expected
    assert metrics['diverged'] is expected


def test_metrics_json_keeps_callers_flag(tmp_path):
    m = {'J0': 1.0, 'J_final': 0.1, 'diverged': True}
    write_metrics_json(tmp_path / 'm.json', m)
    assert json.loads((tmp_path / 'm.json').read_text())['diverged'] is True


def test_csv_roundtrip(tmp_path):
    rng = np.random.default_rng(1)
    cols = {'t': np.arange(1000) * 1e-3, 'J': rng.standard_normal(1000) * 1e-7,
            'cmd.torque.x': rng.standard_normal(1000) * 1e5, 'big': np.full(1000, 1.2345678901e200)}
    cols['J'][3] = np.nan
    cols['J'][4] = np.inf
    cols['J'][5] = -np.inf
    p = write_timeseries_csv(tmp_path / 'ts.csv', cols)
    assert p.read_text().splitlines()[0] == 't,J,cmd.torque.x,big'
    back = read_timeseries_csv(p)
    assert list(back) == list(cols)
    for k in cols:
        np.testing.assert_allclose(back[k], cols[k], rtol=1e-9, err_msg=k)
    assert np.isnan(back['J'][3]) and back['J'][4] == np.inf and back['J'][5] == -np.inf


def test_csv_empty_and_bad_input(tmp_path):
    p = write_timeseries_csv(tmp_path / 'e.csv', {'t': np.zeros(0), 'J': np.zeros(0)})
    back = read_timeseries_csv(p)
    assert list(back) == ['t', 'J'] and back['t'].size == 0
    with pytest.raises(ValueError):
        write_timeseries_csv(tmp_path / 'x.csv', {'t': np.zeros(3), 'J': np.zeros(4)})
    with pytest.raises(ValueError):
        write_timeseries_csv(tmp_path / 'x.csv', {'a,b': np.zeros(3)})


def test_csv_write_speed(tmp_path):
    """200k rows x 20 columns: about 1-2 s on one core (generous bound for a loaded machine)."""
    rng = np.random.default_rng(0)
    cols = {'t': np.arange(200_000) * 1e-3, **{f'c{i}': rng.standard_normal(200_000) for i in range(19)}}
    t0 = time.perf_counter()
    write_timeseries_csv(tmp_path / 'big.csv', cols)
    elapsed = time.perf_counter() - t0
    assert elapsed < 8.0, elapsed
    back = read_timeseries_csv(tmp_path / 'big.csv')
    assert back['t'].size == 200_000 and len(back) == 20


# ----------------------------------------------------------------------------- plotting
def test_decimate_keeps_extremes():
    t = np.arange(200_000) * 1e-3
    y = np.sin(t)
    y[123_457] = 50.0
    y[7] = -9.0
    y[1000:1010] = np.nan
    td, yd = decimate(t, y, max_points=2000)
    assert td.size <= 2002
    assert np.nanmax(yd) == 50.0 and np.nanmin(yd) == -9.0
    assert np.all(np.diff(td) >= 0)
    assert yd[-1] == y[-1] and td[-1] == t[-1]
    small_t, small_y = decimate(t[:100], y[:100])
    assert np.array_equal(small_t, t[:100])


def test_plot_run_from_columns_large(tmp_path):
    """A 200 s run (200k samples) read back from CSV-like columns plots (decimated; its speed is
    measured by bench/, not asserted here)."""
    n = 200_000
    t = np.arange(n) * 1e-3
    J = 2.0 * np.exp(-t / 20) * (1 + 0.1 * np.sin(50 * t)) + 1e-6
    J[-1000:] = np.inf  # a divergent tail must not break the plots
    cols = {'t': t, 'J': J, 'J_measured': J + 1e-3 * np.sin(7 * t), 'uhat': np.sin(t), 'h': 0 * t,
            'x': 1 + np.exp(-t / 30) * np.cos(t), 'y': 1 + np.exp(-t / 30) * np.sin(t), 'heading': t,
            'W': np.cos(t), 'v': np.sin(t), 'cmd.torque.z': np.cos(50 * t), 'cmd.force.x': np.sin(50 * t)}
    avg = {'t': t[::100], 'J': J[::100] * 1.1, 'x': cols['x'][::100], 'y': cols['y'][::100]}
    paths = plot_run(cols, 'unicycle', tmp_path, averaged=avg, title_extra='synthetic')
    assert [p.name for p in paths] == ['unicycle_panels.png', 'unicycle_J.png']
    assert all(_png_ok(p) for p in paths)


def test_plot_overlay(tmp_path):
    t = np.linspace(0, 10, 50_000)
    runs = [(f'delay {d} s', t, np.exp(-t / (1 + d)) + 1e-4) for d in (0.0, 0.1, 0.5)]
    runs.append(('with zeros/nan', t, np.where(t > 5, np.nan, 0.0 * t)))
    p = plot_overlay(runs, tmp_path / 'sub' / 'overlay.png', title='J for several delays')
    assert _png_ok(p) and p.stat().st_size > 10_000
    p2 = plot_overlay(runs[:2], tmp_path / 'lin.png', title='linear', log=False)
    assert _png_ok(p2)


def test_plotting_import_has_no_backend_side_effect():
    import subprocess
    import sys
    code = ('import matplotlib; b = matplotlib.get_backend(); import escvs_ros.analysis.plotting; '
            'import sys; sys.exit(0 if "matplotlib.pyplot" not in sys.modules else 1)')
    r = subprocess.run([sys.executable, '-c', code], cwd=ROOT, env={'PYTHONPATH': str(ROOT), 'MPLBACKEND': 'Agg'},
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr


def test_plot_run_shades_fault_episodes(tmp_path):
    """Fault episodes (escvs-analyze passes the bag's) are shaded on the time axes: the figures
    with one J dropout differ from those without."""
    import matplotlib.image as mpimg

    t = np.arange(5000) * 1e-3
    cols = {'t': t, 'J': np.exp(-t) + 1e-4, 'uhat': np.sin(t), 'h': 0 * t, 'x': t, 'y': t, 'heading': t,
            'W': t, 'v': t, 'cmd.torque.z': t, 'cmd.force.x': t}
    plain = plot_run(cols, 'unicycle', tmp_path / 'a')
    shaded = plot_run(cols, 'unicycle', tmp_path / 'b',
                      episodes=[{'kind': 'J dropout', 'start_s': 2.0, 'length_s': 0.5}])
    for p, q in zip(plain, shaded):
        a, b = mpimg.imread(p), mpimg.imread(q)
        assert a.shape == b.shape
        assert not np.array_equal(a, b), q.name
