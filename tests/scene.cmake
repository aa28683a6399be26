# renderer/scene: glTF loader, animation evaluation, render settings.
deepref_test(scene_test
  SOURCES scene_gltf_test.cpp scene_broken_test.cpp scene_features_test.cpp scene_animation_test.cpp
    scene_settings_test.cpp scene_robustness_test.cpp scene_extras_test.cpp scene_deform_test.cpp
  LIBS deepref_scene LABEL unit)
