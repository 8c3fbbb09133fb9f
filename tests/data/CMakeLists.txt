# Tests of flowclas_data, one binary per unit. Tests on real data (../shared/data) skip when it
# is absent.
foreach(t image_io label_lut cityscapes camvid folder_dataset anomaly_benchmarks dataset_spec
          coco_mask coco_outlier_bank copy_paste_mixer synthetic_scene
          train_loader contact_sheet)
  add_project_test(${t}_test DEPS flowclas_data)
endforeach()
