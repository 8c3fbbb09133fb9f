# Tests of flowclas_data, one binary per unit. Tests on real data (../shared/data) skip when it
# is absent.
foreach(t image_io label_lut cityscapes camvid folder_dataset anomaly_benchmarks dataset_spec
          coco_mask coco_outlier_bank copy_paste_mixer synthetic_scene encoder_description
          builtin_encoder onnx_encoder train_loader contact_sheet dinov2_vit dinov2_encoder)
  add_project_test(${t}_test DEPS flowclas_data)
endforeach()
