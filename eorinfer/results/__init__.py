"""Results: one immutable :class:`Result` for both samplers, netCDF IO, summaries, comparison."""

from eorinfer.products.result import RESULT_SCHEMA, Result
from eorinfer.products.result_io import (
    read_inference_data,
    read_result,
    to_inference_data,
    write_result,
)
from eorinfer.results.compare import compare_results, write_comparison
from eorinfer.results.diagnostics import summarise, write_summary_csv

__all__ = ["RESULT_SCHEMA", "Result", "compare_results", "read_inference_data", "read_result",
           "summarise", "to_inference_data", "write_comparison", "write_result",
           "write_summary_csv"]
