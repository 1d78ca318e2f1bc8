# SynthDark scene material: photographs shipped inside scikit-image's wheel (skimage.data.data_dir,
# never downloaded) and how targets are cut out of them.

# Colour photographs used as backgrounds patches and as training-pair sources.
photos: [astronaut.png, chelsea.png, coffee.png, motorcycle_left.png, motorcycle_right.png, rocket.jpg]
# Grey textures, tinted and tiled into aerial ground (grass, gravel, brick roofs).
textures: [grass.png, gravel.png, brick.png]
# Grey photographs used for training pairs (replicated to three channels, then tinted).
grey_photos: [camera.png, coins.png, moon.png, page.png, text.png, clock_motion.png]

# Targets: a crop of a photograph (fractions x0, y0, x1, y1 of its size) and a mask shape.
# kind: ellipse | roundrect | silhouette (the alpha of `mask_file`) | car (procedural top view).
# class is the UAVDark135-like category the sequence is named after.
targets:
  - {name: motorbike, class: motorbike, file: motorcycle_left.png, crop: [0.15, 0.15, 0.99, 0.95], kind: ellipse}
  - {name: person, class: person, file: astronaut.png, crop: [0.04, 0.02, 0.70, 1.0], kind: ellipse}
  - {name: shuttle, class: object, file: astronaut.png, crop: [0.69, 0.0, 0.86, 0.55], kind: roundrect}
  - {name: cat, class: object, file: chelsea.png, crop: [0.22, 0.0, 0.85, 1.0], kind: ellipse}
  - {name: cup, class: object, file: coffee.png, crop: [0.13, 0.0, 0.75, 0.95], kind: ellipse}
  - {name: helmet, class: object, file: astronaut.png, crop: [0.53, 0.64, 1.0, 1.0], kind: ellipse}
  - {name: horse, class: animal, file: chelsea.png, crop: [0.0, 0.0, 1.0, 1.0], kind: silhouette, mask_file: horse.png}
  - {name: car, class: car, kind: car}
  - {name: bus, class: bus, kind: car, aspect: 2.8}
