"""``python -m experiments`` lists the experiment commands."""

print("python -m experiments.walk    --preset NAME | --spec FILE --out DIR [--robot DIR] [--video] [--force]")
print("python -m experiments.report  --out DIR [--cases ...] [--seeds N] [--ds LIST] [--robot DIR] [--readme FILE]")
print("python -m experiments.bench   [--preset slope] [--robot DIR]  (closed-loop timing)")
