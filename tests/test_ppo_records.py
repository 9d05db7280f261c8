"""What a notebook shows of PPO runs: the progress bar, configs, summaries."""

from __future__ import annotations

from gmrl_lite import ppo
from gmrl_lite.ppo_records import config_table, progress_bar, summary_table


def test_progress_bar_names_the_method_as_the_paper_does():
    cfg = ppo.make_config(env_id="CartPole-v1", method="am-wgm", total_timesteps=512)
    advance = progress_bar(cfg)
    bar = advance.bar
    assert bar.desc.startswith("AM-WGM CartPole-v1") and bar.total == 2
    advance({"avg_return": float("nan")})  # no episode finished yet
    assert bar.postfix == "training return – (no episode ended)" and bar.n == 1
    assert not bar.disable  # still open
    advance({"avg_return": 21.456})
    assert bar.postfix == "training return 21.5" and bar.n == 2
    assert bar.disable  # closed at its total: drawn as finished


def test_config_table_names_fields_in_words_and_methods_as_the_paper():
    configs = {
        m: ppo.make_config(env_id="CartPole-v1", method=m)
        for m in ("wogm", "m-wgm", "am-wgm")
    }
    fields = ["learning_rate", "uses_global_clip", "mask_init"]
    styler = config_table(configs, fields)
    table = styler.data
    assert list(table.columns) == ["setting", "field", "WOGM", "M-WGM", "AM-WGM"]
    assert table.field.tolist() == fields  # what make_config takes
    assert table.setting[0].startswith("Adam's learning rate")
    assert table.setting[1].startswith("global gradient-norm clipping")
    assert "$M_\\zeta$" in table.setting[2] and "M_ζ" not in table.setting[2]
    assert table.loc[1, "WOGM"] == "True" and table.loc[1, "M-WGM"] == "False"
    assert "lam" not in styler.to_html().split("<tbody")[0]  # no raw header


def test_summary_table_rounds_and_names_columns():
    summaries = {
        "wogm": {"max_avg_return": 44.40159, "sps": 1200.188047},
        "m-wgm": {"max_avg_return": float("nan"), "sps": 998.6},
    }
    styler = summary_table(summaries, ["max_avg_return", "sps"])
    assert list(styler.data.index) == ["WOGM", "M-WGM"]
    assert list(styler.data.columns) == [
        "max moving-average return",
        "steps per second",
    ]
    html = styler.to_html()
    assert "44.4<" in html and "1200<" in html and "999<" in html
    assert "–" in html and "1200.188" not in html and "sps" not in html
