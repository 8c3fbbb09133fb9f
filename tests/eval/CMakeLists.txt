# Tests of flowclas_eval, one binary per unit. Golden values come from
# tests/reference/make_metric_fixtures.py and make_eval_smoothing_fixtures.py (scikit-learn,
# NumPy, PyTorch); the committed JSON fixtures are read with nlohmann-json.
find_package(nlohmann_json REQUIRED)
foreach(t pixel_labels pixel_metrics exact_metrics binned_metrics mask_smoothing mask_io
          graph_segmenter npy_io hdf5_io benchmark_export heatmap plot_canvas pr_curve_plot
          score_histogram metrics_report training_curves benchmark_run)
  add_project_test(${t}_test DEPS flowclas_eval nlohmann_json::nlohmann_json)
endforeach()
