# client-web/: what `meson install` puts in DATADIR/avatar/client-web (the
# config's web_root there): the page, its modules, the protocol codec (the
# symlink's target, proto/avatar-proto.js) and the parts of three.js the page
# imports (npm ci fills node_modules/ before the build; setup.sh does it).
web_dir = avatar_datadir / 'client-web'
install_data('index.html', 'style.css', install_dir : web_dir)
install_subdir('js', install_dir : web_dir)
install_data(meson.project_source_root() / 'proto' / 'avatar-proto.js', install_dir : web_dir)

three = 'node_modules' / 'three'
if fs.is_file(three / 'build' / 'three.module.js')
  install_data(three / 'package.json', three / 'LICENSE', install_dir : web_dir / three)
  install_data(three / 'build' / 'three.module.js', three / 'build' / 'three.core.js',
    install_dir : web_dir / three / 'build')
  install_data(three / 'examples' / 'jsm' / 'loaders' / 'BVHLoader.js',
    install_dir : web_dir / three / 'examples' / 'jsm' / 'loaders')
  install_data(three / 'examples' / 'jsm' / 'controls' / 'OrbitControls.js',
    install_dir : web_dir / three / 'examples' / 'jsm' / 'controls')
else
  warning('client-web/node_modules/three is missing (npm ci in client-web): ' +
          'meson install will leave the web client without three.js')
endif
