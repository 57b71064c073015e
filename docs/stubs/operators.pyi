# The operators room adds no classes or functions to sasc._sasc (pure Python:
# sasc.operators). Nothing to assemble into _sasc.pyi from this room.
