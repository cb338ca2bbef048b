ob_num: 2
ob1: {object_name: car, confidence_score: 0.8, bbox_x1: 10, bbox_x2: 50, bbox_y1: 5, bbox_y2: 40}
ob2: {object_name: person, confidence_score: 0.6, bbox_x1: 5, bbox_x2: 25, bbox_y1: 7, bbox_y2: 60}
