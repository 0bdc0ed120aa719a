# Google Benchmark programs; `make bench` runs them (bench/run.sh).
