# GitHub Actions: the verification suite split over a 4-way matrix, then one merge job.
# Copy to .github/workflows/trussclimb.yml. Each shard runs a quarter of the cases (split by
# a stable hash of the case id, so the four parts cover every case exactly once); the merge
# job checks that every shard and every case is there and publishes one JUnit report.
name: trussclimb verify

on: [push, pull_request]

jobs:
  verify:
    runs-on: ubuntu-latest
    strategy:
      fail-fast: false          # every shard reports, also when one fails
      matrix:
        shard: [0, 1, 2, 3]
    steps:
      - uses: actions/checkout@v4
      - uses: dtolnay/rust-toolchain@stable
      - name: Install trussclimb
        run: cargo install --locked --git https://github.com/OWNER/trussclimb trussclimb
      - name: Verify shard ${{ matrix.shard }} of 4
        env:
          TRUSSCLIMB_SHARD: ${{ matrix.shard }}/4
        run: |
          trussclimb verify trusses/ --seeds 1..20 \
            --jsonl shard-${{ matrix.shard }}.jsonl \
            --junit shard-${{ matrix.shard }}.xml \
            --record-dir recordings
      - name: Keep the shard's results and the recordings of failing cases
        if: always()
        uses: actions/upload-artifact@v4
        with:
          name: shard-${{ matrix.shard }}
          path: |
            shard-${{ matrix.shard }}.jsonl
            shard-${{ matrix.shard }}.xml
            recordings/

  merge:
    needs: verify
    if: always()                # merge also when a shard failed: the report says which cases
    runs-on: ubuntu-latest
    steps:
      - uses: dtolnay/rust-toolchain@stable
      - name: Install trussclimb
        run: cargo install --locked --git https://github.com/OWNER/trussclimb trussclimb
      - uses: actions/download-artifact@v4
        with:
          pattern: shard-*
          merge-multiple: true
      - name: Merge (exit 2 if a shard or a case is missing or twice)
        run: trussclimb report merge shard-*.jsonl --junit trussclimb.xml
      - name: Publish the test report
        if: always()
        uses: mikepenz/action-junit-report@v4
        with:
          report_paths: trussclimb.xml
