image: [unclosed
resolution: 0.1
