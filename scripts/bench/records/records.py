# Record updates (see records.ccl). Records are dicts; `r << s` is `r | s`, which builds a new
# dict (keeping r's field order) as CCL builds a new record.
import sys


def show(v):
    if isinstance(v, dict):
        return "[ " + ", ".join(f"{k} := {show(x)}" for k, x in v.items()) + " ]"
    if isinstance(v, str):
        return '"' + v + '"'
    return str(v)


def main():
    n, t = 2000000, 0
    ball = {"x": 500, "v": 3, "bounces": 0, "name": "ball"}
    walls = {"lo": {"at": 0, "hits": 0}, "hi": {"at": 1000, "hits": 0}}
    stats = {"steps": 0, "far": 0}
    sample = {"x": 0, "at": 0, "tag": "s"}
    while True:
        if True:
            ball["x"] = ball["x"] + ball["v"]
            stats["steps"] = stats["steps"] + 1
            t += 1
        if ball["x"] >= walls["hi"]["at"] and ball["v"] > 0:
            ball = ball | {"v": 0 - ball["v"], "bounces": ball["bounces"] + 1}
            walls["hi"]["hits"] = walls["hi"]["hits"] + 1
        if ball["x"] <= walls["lo"]["at"] and ball["v"] < 0:
            ball = ball | {"v": 1 + t % 5, "bounces": ball["bounces"] + 1}
            walls["lo"]["hits"] = walls["lo"]["hits"] + 1
        if ball["x"] > 900 or ball["x"] < 100:
            stats["far"] = stats["far"] + 1
        if t % 2 == 0:
            sample = sample | {"x": ball["x"], "at": t}
        if t % 1000 == 0:
            walls = walls | {"hi": walls["hi"] | {"at": 900 + t % 200}}
        if t >= n:
            print(show(ball), show(walls), show(stats), show(sample), sep="\n")
            sys.exit(0)


main()
