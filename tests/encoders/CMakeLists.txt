# Tests of flowclas_encoders: the committed descriptions and padding, the spec grammar, the built-in
# encoder, OpenCV DNN encoders on the real models (skipped without ../shared/data), the DINOv2 ViT
# against the PyTorch fixtures, and the DINOv2 encoder.
foreach(t encoder_description encoder_factory builtin_encoder onnx_encoder dinov2_vit
          dinov2_encoder)
  add_project_test(${t}_test DEPS flowclas_encoders flowclas_data)
endforeach()
