"""scripts/plot_training.py (Figure 4): no last-100 point before 100 episodes exist, and a
log steps axis when the runs' lengths differ more than 10x (issue 11)."""
import importlib.util
import pathlib

REPO = pathlib.Path(__file__).resolve().parents[2]


def load_script():
    spec = importlib.util.spec_from_file_location("plot_training", REPO / "scripts" / "plot_training.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def write_progress(path, rows):
    path.write_text("steps,episodes,ep_return_mean,success_rate,eval_return\n" +
                    "".join(f"{s},{e},{r},{p},{v}\n" for s, e, r, p, v in rows))


def test_windowed_metrics_start_at_100_episodes(tmp_path):
    plot = load_script()
    csv = tmp_path / "progress.csv"
    # A SAC-like start: the first success among 3 episodes is a spurious 100 %.
    write_progress(csv, [(1000, 3, -50.0, 1.0, -60.0), (5000, 99, -40.0, 0.5, "nan"),
                         (9000, 100, -30.0, 0.4, -20.0), (13000, 180, -20.0, 0.6, -10.0)])
    assert plot.read(str(csv), "success_rate") == ([9000.0, 13000.0], [40.0, 60.0])
    assert plot.read(str(csv), "ep_return_mean") == ([9000.0, 13000.0], [-30.0, -20.0])
    # Deterministic evaluations are not windowed: every finite row counts.
    assert plot.read(str(csv), "eval_return") == ([1000.0, 9000.0, 13000.0], [-60.0, -20.0, -10.0])


def draw(plot, monkeypatch, out, *args):
    monkeypatch.setattr("sys.argv", ["plot_training.py", *map(str, args), "-o", str(out)])
    plot.main()
    ax = plot.plt.gcf().axes[0]
    plot.plt.close("all")
    return ax


def test_runs_of_very_different_lengths_get_a_log_axis(tmp_path, monkeypatch):
    plot = load_script()
    short, long_ = tmp_path / "sac.csv", tmp_path / "ppo.csv"
    write_progress(short, [(s, 100 + s // 1000, -10.0, 0.5, -5.0) for s in range(20000, 200001, 20000)])
    write_progress(long_, [(s, 100 + s // 1000, -10.0, 0.5, -5.0) for s in range(400000, 4000001, 400000)])
    out = tmp_path / "figure4.png"
    # A 200k-step SAC run beside a 4M-step PPO run: log steps, both readable.
    ax = draw(plot, monkeypatch, out, short, long_, "--label", "SAC", "--label", "PPO", "--metric", "success_rate")
    assert ax.get_xscale() == "log"
    assert out.stat().st_size > 0
    # Two runs of one length: linear.
    ax = draw(plot, monkeypatch, out, long_, long_, "--metric", "success_rate")
    assert ax.get_xscale() == "linear"
