# Example: run the smoke suite on every push and keep its report.
name: smoke report
on: [push, pull_request]
jobs:
  smoke:
    runs-on: ubuntu-latest
    steps:
      - uses: actions/checkout@v4
      - uses: actions/setup-python@v5
        with:
          python-version: "3.11"
      - name: Install
        run: python -m venv .venv && .venv/bin/pip install -e .
      - name: Smoke suite (fails the job when an expectation fails)
        run: .venv/bin/fistool report smoke --out reports/smoke --jobs 2
      - name: Upload the report
        if: always()
        uses: actions/upload-artifact@v4
        with:
          name: smoke-report
          path: reports/smoke
